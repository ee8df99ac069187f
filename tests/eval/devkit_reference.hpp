// A deliberately naive re-statement of the KITTI devkit's evaluation, for tests only: it follows the
// devkit's structure step by step (cleanData per difficulty, computeStatistics recomputing every overlap for
// every frame and score threshold, a DontCare loop per area), without any of the engine's caching or
// pruning. The engine's evaluate() must give bitwise the same curves.
#pragma once
#include <vector>

#include "snvc/eval/kitti_eval.hpp"

namespace snvc::eval::testing {

struct ReferenceCurves {
  Curve precision{};
  Curve aos{};
  int n_gt = 0;
};

// One class, metric and difficulty (0 easy, 1 moderate, 2 hard).
ReferenceCurves reference_curve(const std::vector<Frame>& frames, const ClassSpec& spec, Metric metric,
                                int difficulty, bool compute_aos);

}  // namespace snvc::eval::testing
