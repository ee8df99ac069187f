// Photometric cost of 3D point sets moved along a direction (the stereo alignment stage, docs/cascade.md): for box
// b with points p_i (camera frame, metres), unit direction u_b and displacement d_b, and offset k (lam_k = lam0 +
// k * step metres),
//   q_i = p_i + lam_k u_b, r_i = q_i + d_b (second_fixed: r_i = p_i + d_b, the offset moves q_i only),
//   (ul, vl) = P2 q_i, (ur, vr) = P3 r_i (pixels, pixel centres at integers),
//   cost[b, k] = mean over the points inside both images (0 <= u < W - 1, 0 <= v < H - 1) of
//                |bilinear(left, ul, vl) - bilinear(right, ur, vr)|   (grey levels)
// and -1 (no cost) when any q_i or r_i has z < 0.5 m or fewer than min_inside of the box's points are inside both
// images. Two uses: stereo (left, right: the pair; d_b = 0; u_b the viewing ray) and temporal (left: this frame's
// left image, right: the previous frame's, P3 = P2, second_fixed, d_b: the box's move back to the previous frame).
// Tensors: left, right [H, W] grey; points [N, 4] (x, y, z, unused); boxes [B, 12] = (first point, point count,
// 0, 0, ux, uy, uz, 0, dx, dy, dz, 0) with first and count exact in float (< 2^24); cost [B, offsets].
#pragma once
#include <array>
#include <vector>

#include "snvc/ops/common.hpp"

namespace snvc::ops {

struct StereoCostGeometry {
  std::array<double, 12> P2{}, P3{};  // row-major 3x4 projections of the left and right images
  double lam0 = -2.0, step = 0.02;    // offsets lam0 + k * step, k < offsets, metres
  int offsets = 201;
  double min_inside = 0.3;  // share of a box's points that must fall inside both images
  bool second_fixed = false;  // the right image's points stay at p_i + d_b
};

void stereo_cost(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& left, const vk::Tensor& right,
                 const vk::Tensor& points, const vk::Tensor& boxes, const vk::Tensor& cost, const StereoCostGeometry& g);

// The same in double on the host; left/right row-major [H, W].
std::vector<float> stereo_cost_reference(const std::vector<float>& left, const std::vector<float>& right, int W, int H,
                                         const std::vector<float>& points, const std::vector<float>& boxes,
                                         const StereoCostGeometry& g);

}  // namespace snvc::ops
