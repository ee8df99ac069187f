// Trilinear grid sampling of a 3D volume, exactly PyTorch's grid_sample on a 5-D input (mode='bilinear',
// which is trilinear there, padding_mode='zeros', align_corners=false|true), written into a tensor at a
// channel offset:
//   vol [N, C, D, H, W]; grid [N, P, 3] of (x, y, z) normalised to [-1, 1] (x along W, y along H, z along D;
//   any shape [N, ..., 3] with P points per sample); out [N, Ctot, ...] (any rank >= 3) whose trailing dims
//   multiply to P, the points in row-major order. The op writes channels [c0, c0 + C) of out and leaves the
//   others untouched (a grid coordinate that is NaN gives 0).
// Large tensors run as several dispatches (by samples, channels, points), each binding under the device's
// texel-buffer limit L = ctx.max_texels(4) floats (maxTexelBufferElements; 128 M floats = 512 MiB on
// lavapipe, so its [1, 64, 48, 96, 312] volume at 1.17 M points is one dispatch there). When one channel of
// the volume (D * H * W floats) exceeds L, the volume is bound as overlapping slabs of floor(L / (H * W))
// planes along D and every point is sampled by the one slab that holds both of its planes floor(z) and
// floor(z) + 1 (each slab's dispatch reads the whole grid again). Limit: two planes of one channel (2 * H * W
// floats) must fit L, else snvc::Error naming the volume.
#pragma once
#include <cstdint>
#include <vector>

#include "snvc/ops/common.hpp"

namespace snvc::ops {

void grid_sample_3d(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& vol, const vk::Tensor& grid,
                    const vk::Tensor& out, bool align_corners, int64_t c0 = 0);

// CPU reference: returns [N, C, P] (double arithmetic, PyTorch's formulas).
std::vector<float> grid_sample_3d_reference(const std::vector<float>& vol, const vk::Shape& vol_shape,
                                            const std::vector<float>& grid, bool align_corners);

}  // namespace snvc::ops
