// Bilinear grid sampling of a 2D feature map, exactly PyTorch's grid_sample(mode='bilinear',
// padding_mode='zeros', align_corners=false|true), written into a voxel tensor:
//   feat [N, C, Hf, Wf]; grid [N, P, 2] of (x, y) normalised to [-1, 1] (x along the width; any shape
//   [N, ..., 2] with P points per sample); out [N, Ctot, D, H, W] (any rank >= 3) with D*H*W = P, the points
//   in row-major voxel order. The op writes channels [c0, c0 + C) of out and leaves the others untouched, so
//   the left and right views fill channels [0, C) and [C, 2C) of one voxel tensor without a concat.
// Large tensors run as several dispatches (by samples, channels, points); one channel plane of the feature map
// must fit one binding (ctx.max_texels(4)), else snvc::Error.
#pragma once
#include <array>
#include <cstdint>
#include <vector>

#include "snvc/ops/common.hpp"
#include "snvc/ops/conv.hpp"

namespace snvc::ops {

void grid_sample(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& feat, const vk::Tensor& grid,
                 const vk::Tensor& out, bool align_corners, int64_t c0 = 0);

// Both views at once, straight into a convolution's packed input (the voxel [N, 2C, D, H, W] is never written
// in NCDHW): feat_left/right [N, C, Hf, Wf] (C a multiple of 4), grids [N, D*H*W, 2], voxel = {D, H, W},
// out of shape layout.shape(N) with layout.c4 = 2C/4. Equals pack_reference(voxel) of the two grid_samples.
void grid_sample_packed(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& feat_left, const vk::Tensor& feat_right,
                        const vk::Tensor& grid_left, const vk::Tensor& grid_right, const std::array<int64_t, 3>& voxel,
                        const vk::Tensor& out, const PackedLayout& layout, bool align_corners);

// CPU reference: returns [N, C, P] (double arithmetic, PyTorch's formulas).
std::vector<float> grid_sample_reference(const std::vector<float>& feat, const vk::Shape& feat_shape,
                                         const std::vector<float>& grid, bool align_corners);

}  // namespace snvc::ops
