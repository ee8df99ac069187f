// Plane-sweep concatenation volume (DSGN / PSMNet style; docs/spec/main_scale.md §4):
//   left, right [N, C, H, W]; shifts [N, D] (a device tensor, in feature pixels, one per sample and plane, so
//   one recorded command buffer serves frames with different calibrations); out [N, 2C, D, H, W]:
//     out[n, c, k, h, w]     = left[n, c, h, w]
//     out[n, C + c, k, h, w] = right[n, c, h, x] linearly interpolated along the row at x = w - shifts[n, k]:
//       x0 = floor(x), x1 = min(x0 + 1, W - 1), t = x - x0, value = (1 - t) * right[x0] + t * right[x1];
//       0 when x < 0 or x > W - 1 (also for a NaN shift).
// Any shift is allowed (fractional, negative, larger than W). The two halves run as separate dispatches, each
// split into (sample, channel, plane) boxes so that every binding stays under the device's texel-buffer limit
// (ctx.max_texels(4) floats; 128 M = 512 MiB on lavapipe, so its 351 MiB default volume is one dispatch per
// half there): one plane of one channel (H * W floats) must fit one binding, and H * W <= 64 * 65535,
// else snvc::Error.
#pragma once
#include <cstdint>
#include <vector>

#include "snvc/ops/common.hpp"

namespace snvc::ops {

void plane_sweep(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& left, const vk::Tensor& right,
                 const vk::Tensor& shifts, const vk::Tensor& out);

// CPU reference (double arithmetic): left, right of feat_shape [N, C, H, W], shifts [N, planes]; returns
// [N, 2C, planes, H, W].
std::vector<float> plane_sweep_reference(const std::vector<float>& left, const std::vector<float>& right,
                                         const vk::Shape& feat_shape, const std::vector<float>& shifts,
                                         int64_t planes);

}  // namespace snvc::ops
