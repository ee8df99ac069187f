// Angles of KITTI boxes, one definition for the whole engine (V's refinement, M's decoding, the cascade policy).
#pragma once

namespace snvc::geometry {

// Wraps into [-pi, pi] by adding/subtracting 2 pi (the official code's loops); angles beyond 8 pi are first reduced
// exactly (std::remainder), so any finite angle takes constant time. Non-finite angles come back unchanged.
double wrap_pi(double a);
// KITTI's observation angle of a box at (x, z) with rotation ry: alpha = ry - atan2(-z, x) - pi/2 (the official V
// code's form, docs/spec/va_model.md §4.6; equal to ry - atan2(x, z) up to rounding), wrapped.
double alpha_of(double x, double z, double ry);

}  // namespace snvc::geometry
