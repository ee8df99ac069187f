// Average pooling along one axis with kernel = stride = k (no padding; a remainder of the axis is dropped, as
// PyTorch's floor mode does), e.g. the trunk's AvgPool3d((4, 1, 1)) over H of [N, C, H, W, L]; and the BEV
// reshape [N, C, H, W, L] -> [N, C*H, W, L] with channel = c*H + h, which is a free view of the same memory.
// Large tensors run as several dispatches; one pooling window ((k - 1) * inner + 1 elements, inner = the
// product of the axes after `axis`) must fit one binding, else snvc::Error.
#pragma once
#include <cstdint>
#include <vector>

#include "snvc/ops/common.hpp"

namespace snvc::ops {

// The output shape: in with dim(axis) replaced by dim(axis) / k.
vk::Shape avg_pool_axis_shape(const vk::Shape& in, int axis, int k);
void avg_pool_axis(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& in, const vk::Tensor& out, int axis,
                   int k);
std::vector<float> avg_pool_axis_reference(const std::vector<float>& in, const vk::Shape& in_shape, int axis,
                                           int k);

// AvgPool2d(kernel = stride = k, no padding, floor mode), the SPP branches' pooling: in [N, C, H, W] ->
// out [N, C, H / k, W / k] (the right and bottom remainders are dropped). Output boxes (runs of planes, rows
// or row pieces) run as separate dispatches so that every binding stays under the device's texel-buffer
// limit; one output's window ((k - 1) * W + k elements) must fit one binding, else snvc::Error.
vk::Shape avg_pool2d_shape(const vk::Shape& in, int k);  // snvc::Error unless rank 4 and 1 <= k <= H, W
void avg_pool2d(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& in, const vk::Tensor& out, int k);
std::vector<float> avg_pool2d_reference(const std::vector<float>& in, const vk::Shape& in_shape, int k);

// [N, C, H, W, L] viewed as [N, C*H, W, L] (bird's-eye view: channel c*H + h). No copy, no dispatch.
vk::Tensor bev_view(const vk::Tensor& t);

}  // namespace snvc::ops
