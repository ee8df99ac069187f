// Linear resize with PyTorch's F.interpolate(size=..., mode="bilinear" / "trilinear") semantics,
// align_corners true or false: the SPP branches (pooled maps bilinear-resized back to 1/4 resolution) and the
// depth head (the 1-channel cost volume trilinear-resized to full resolution).
//   2D: in [N, C, H, W] -> out [N, C, Ho, Wo];   3D: in [N, C, D, H, W] -> out [N, C, Do, Ho, Wo]
// Per axis (n_in -> n_out), as PyTorch computes it in fp32:
//   align_corners true:  src = dst * ((n_in - 1) / (n_out - 1))   (0 when n_out == 1)
//   align_corners false: src = max(0, (dst + 0.5) * (n_in / n_out) - 0.5)
//   i0 = floor(src), i1 = min(i0 + 1, n_in - 1), weight of i1 = src - i0 (so a size-1 source axis is
//   broadcast); an axis with n_in == n_out is copied.
// The output is split into several dispatches (boxes of whole planes, rows or row pieces) so that every
// binding stays under the device's texel-buffer limit; snvc::Error if not even one output element's taps fit.
#pragma once
#include <vector>

#include "snvc/ops/common.hpp"

namespace snvc::ops {

void resize_linear(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& in, const vk::Tensor& out,
                   bool align_corners);
std::vector<float> resize_linear_reference(const std::vector<float>& in, const vk::Shape& in_shape,
                                           const vk::Shape& out_shape, bool align_corners);

}  // namespace snvc::ops
