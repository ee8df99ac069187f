#include "snvc/refine/postprocess.hpp"

#include <cmath>
#include <numbers>

namespace snvc::refine {

Refinement refine_box(const geometry::Box3d& b, const model::Config& cfg, const float* ncf,
                      const float* coords, PartsMode mode) {
  Refinement r;
  r.x = b.x, r.z = b.z, r.ry = b.ry;
  const size_t map = static_cast<size_t>(cfg.grid[2]) * cfg.grid[1];
  bool keep = true;
  for (int p = 0; p < 9; ++p) {
    const float* m = ncf + p * map;
    float best = m[0];
    for (size_t i = 0; i < map; ++i) {
      const float v = m[i];
      if (!(v >= -1.0f && v <= 2.0f)) keep = false;  // NaN fails too
      if (v > best) best = v;
    }
    r.conf[p] = best;
  }
  const auto pts = geometry::box_points(b);
  for (int p = 0; p < 9; ++p) r.src[p] = Eigen::Vector2d(pts[p].x(), pts[p].z());
  const double s = std::sin(b.ry), c = std::cos(b.ry);
  const Eigen::Vector2d centre(b.x, b.z);  // (c_x, c_z): the geometric centre's BEV = the bottom centre's
  for (int p = 0; p < 9; ++p) {
    const double xp = cfg.x_range[0] + coords[2 * p] * (cfg.x_range[1] - cfg.x_range[0]);
    const double zp = cfg.z_range[0] + coords[2 * p + 1] * (cfg.z_range[1] - cfg.z_range[0]);
    r.dst[p] = centre + xp * Eigen::Vector2d(-s, -c) + zp * Eigen::Vector2d(c, -s);
  }
  r.kept = keep;
  if (!keep) return r;
  double x, z, ry;
  if (mode == PartsMode::kCenter) {
    x = r.dst[0].x(), z = r.dst[0].y(), ry = b.ry;
  } else {
    Eigen::Vector2d mu_s = Eigen::Vector2d::Zero(), mu_d = Eigen::Vector2d::Zero();
    for (int p = 0; p < 9; ++p) mu_s += r.src[p], mu_d += r.dst[p];
    mu_s /= 9, mu_d /= 9;
    Eigen::Matrix2d H = Eigen::Matrix2d::Zero();
    for (int p = 0; p < 9; ++p) H += r.conf[p] * (r.src[p] - mu_s) * (r.dst[p] - mu_d).transpose();
    r.phi = std::atan2(H(0, 1) - H(1, 0), H(0, 0) + H(1, 1));
    x = mu_d.x(), z = mu_d.y(), ry = wrap_pi(b.ry - r.phi);
  }
  // The repo keeps the refined sample in float32.
  r.x = static_cast<float>(x), r.z = static_cast<float>(z), r.ry = static_cast<float>(ry);
  return r;
}

}  // namespace snvc::refine
