// Height pooling of a world volume into bird's-eye-view channels (M's rpn3d_pool + BEV reshape,
// docs/spec/main_scale.md §7): in [N, C, Z, Y, X] (axes: depth, height, width of the world grid) ->
//   out[n, c * (Y / k) + y', z, x] = mean over t < k of in[n, c, z, y' * k + t, x]
// (AvgPool3d((1, k, 1)) then permute to (C, Y', Z, X) and merge C and Y': feature-major, height-minor).
// Y must be a multiple of k. Large tensors run as several dispatches, each binding under the device's limit.
#pragma once
#include <vector>

#include "snvc/ops/common.hpp"

namespace snvc::ops {

vk::Shape bev_pool_shape(const vk::Shape& in, int k);
void bev_pool(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& in, const vk::Tensor& out, int k);
std::vector<float> bev_pool_reference(const std::vector<float>& in, const vk::Shape& in_shape, int k);

}  // namespace snvc::ops
