#include "snvc/geometry/angles.hpp"

#include <cmath>
#include <numbers>

namespace snvc::geometry {

double wrap_pi(double a) {
  constexpr double kPi = std::numbers::pi;
  if (!std::isfinite(a)) return a;
  // Far outside the range, subtracting 2*pi in a loop makes no progress (|a| >~ 1e16) or takes hours (1e11):
  // reduce exactly first. Inside it, the loop below is what the reference does (same bits).
  if (std::abs(a) > 8 * kPi) a = std::remainder(a, 2 * kPi);
  while (a > kPi) a -= 2 * kPi;
  while (a < -kPi) a += 2 * kPi;
  return a;
}

double alpha_of(double x, double z, double ry) { return wrap_pi(ry - std::atan2(-z, x) - std::numbers::pi / 2); }

}  // namespace snvc::geometry
