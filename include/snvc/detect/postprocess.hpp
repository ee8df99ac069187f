// M's post-processing on the host (docs/spec/main_scale.md §8, §9): scores, anchor decoding, per-class rotated
// bird's-eye-view NMS and the max-boxes cut, from the two head outputs downloaded after a run.
//   bbox_cls [A*K, Z, X]: channel a*K + c (heading a, class c); score = sigmoid.
//   bbox_reg [K*(6+A), Z, X]: channel c*(6+A) + t, t = 0..2 (dx, dy, dz) metres, 3..5 (dh, dw, dl) log ratios,
//            6 + a the heading residual r of heading a.
// BEV map rows are world-grid Z (row 0 far), columns X (column 0 at grid_x[0]); anchor (i, j, a, c) sits at
// (x_j, anchor_y[c], z_i) with heading 2*pi*a/A; decoded ry = 2*pi*a/A + (pi/A)*tanh(r) wrapped to (-pi, pi].
#pragma once
#include <Eigen/Core>
#include <string>
#include <vector>

#include "snvc/kitti/label.hpp"
#include "snvc/model/main_config.hpp"

namespace snvc::detect {

struct Candidate {
  int cls = 0;
  double score = 0;
  int64_t index = 0;  // flat (i, j, a, c) position: ((i * X + j) * A + a) * K + c
  double h = 0, w = 0, l = 0, x = 0, y = 0, z = 0, ry = 0;  // y: bottom centre (KITTI)
};

// Every anchor scoring above cfg.score_threshold, the cfg.pre_nms_top highest (descending score; equal scores
// by ascending flat index), decoded.
std::vector<Candidate> decode_candidates(const model::MainConfig& cfg, const float* bbox_cls, const float* bbox_reg);

// Greedy per-class NMS (descending score): a box is dropped when its BEV IoU (eval::bev_overlap, the true
// footprint) with a kept box of its class exceeds `threshold`. Returns the kept indices in descending score order.
std::vector<size_t> rotated_nms(const std::vector<Candidate>& c, double threshold);

// The whole of §9: decode, NMS, then if more than max_boxes remain keep those with score >= max(threshold,
// max_boxes-th highest score) (ties may keep a few more). Boxes in descending score order, as KITTI objects:
// type = class name, truncated -1, occluded -1, alpha = ry - atan2(x, z) wrapped to [-pi, pi], box2d = the 8
// corners projected with P2 (the original image's), clipped to [0, width - 1] x [0, height - 1].
std::vector<kitti::Object> postprocess(const model::MainConfig& cfg, const float* bbox_cls, const float* bbox_reg,
                                       const Eigen::Matrix<double, 3, 4>& P2, int width, int height);

}  // namespace snvc::detect
