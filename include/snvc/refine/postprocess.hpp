// Post-processing of one proposal (docs/spec/va_model.md §4): the filter, part confidences, decoding of the
// predicted part coordinates into bird's-eye-view points, the confidence-weighted rigid 2D registration
// (unweighted centroids, closed form of the Kabsch fit) and the refined x, z, ry; alpha recomputed (§4.6).
#pragma once
#include <array>

#include "snvc/geometry/angles.hpp"
#include "snvc/geometry/roi.hpp"
#include "snvc/model/config.hpp"

namespace snvc::refine {

enum class PartsMode { kAll, kCenter };  // kCenter: the paper's centre-only ablation (K = 1)

struct Refinement {
  bool kept = false;                   // the filter: every raw part-map value in [-1, 2]
  std::array<double, 9> conf{};        // per-part max of the raw map
  std::array<Eigen::Vector2d, 9> dst;  // predicted BEV points (camera x, z)
  std::array<Eigen::Vector2d, 9> src;  // the proposal's BEV points (camera x, z)
  double phi = 0;                      // registration rotation (radians)
  double x = 0, z = 0, ry = 0;         // the refined values (the input's when not kept), rounded to float32
};

// ncf: the proposal's raw part maps [9, N_l, N_w]; coords: [9, 2] = (q_x, q_z) in (0, 1).
Refinement refine_box(const geometry::Box3d& b, const model::Config& cfg, const float* ncf,
                      const float* coords, PartsMode mode = PartsMode::kAll);

// The angle helpers (snvc/geometry/angles.hpp), also under refine:: for its callers.
using geometry::alpha_of;
using geometry::wrap_pi;

}  // namespace snvc::refine
