#include "lidar.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <limits>

#include "render.hpp"

namespace snvc::synth {

using Eigen::Vector3d;

std::vector<double> hdl64_elevations() {
  std::vector<double> e;
  for (int i = 0; i < 32; ++i) e.push_back(2.0 - i / 3.0);
  for (int i = 0; i < 32; ++i) e.push_back(-8.83 - 0.5 * i);
  return e;
}

namespace {

bool ray_aabb(const Vector3d& o, const Vector3d& inv_d, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi,
              double tmax) {
  double t0 = 0, t1 = tmax;
  for (int i = 0; i < 3; ++i) {
    double a = (lo[i] - 1e-4 - o[i]) * inv_d[i], b = (hi[i] + 1e-4 - o[i]) * inv_d[i];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
    if (t0 > t1) return false;
  }
  return true;
}

// Moller-Trumbore; returns the ray parameter or +inf.
double ray_tri(const Vector3d& o, const Vector3d& d, const Tri& t) {
  const Vector3d p0 = t.p[0].cast<double>(), e1 = t.p[1].cast<double>() - p0, e2 = t.p[2].cast<double>() - p0;
  const Vector3d pv = d.cross(e2);
  const double det = e1.dot(pv);
  if (std::fabs(det) < 1e-14) return std::numeric_limits<double>::infinity();
  const double inv = 1.0 / det;
  const Vector3d tv = o - p0;
  const double u = tv.dot(pv) * inv;
  if (u < 0 || u > 1) return std::numeric_limits<double>::infinity();
  const Vector3d qv = tv.cross(e1);
  const double v = d.dot(qv) * inv;
  if (v < 0 || u + v > 1) return std::numeric_limits<double>::infinity();
  const double s = e2.dot(qv) * inv;
  return s > 1e-6 ? s : std::numeric_limits<double>::infinity();
}

}  // namespace

std::vector<float> cast_lidar(const Scene& s, const LidarPattern& pat) {
  const auto& Tr = s.calib.Tr_velo_to_cam;
  const Eigen::Matrix3d R = s.calib.R0_rect * Tr.leftCols<3>();
  const Vector3d origin = s.calib.R0_rect * Tr.col(3);
  int ground_tri = -1;
  for (const Obj& o : s.objs)
    if (o.kind == Kind::Ground && o.tri_end > o.tri_begin) ground_tri = o.tri_begin;
  std::vector<float> out;
  const double deg = 3.14159265358979323846 / 180.0;
  const int n_az = static_cast<int>(std::floor(2 * pat.az_half_deg / pat.az_step_deg)) + 1;
  for (double el : hdl64_elevations()) {
    for (int ia = 0; ia < n_az; ++ia) {
      const double az = (pat.az_half_deg - ia * pat.az_step_deg) * deg;  // left to right
      const Vector3d dv(std::cos(el * deg) * std::cos(az), std::cos(el * deg) * std::sin(az),
                        std::sin(el * deg));
      const Vector3d d = R * dv;
      const double dn = d.norm();
      const Vector3d inv_d(1.0 / d.x(), 1.0 / d.y(), 1.0 / d.z());
      double best = pat.max_range / dn;  // ray parameter (velodyne metres per unit of dv)
      int best_tri = -1;
      // Ground plane y = ground_y (the ground tiles cover x in [-200, 200], z in [-20, 400]).
      if (d.y() > 1e-9) {
        const double t = (s.ground_y - origin.y()) / d.y();
        const Vector3d X = origin + t * d;
        if (t > 0 && t < best && X.x() > -200 && X.x() < 200 && X.z() > -20 && X.z() < 400) {
          best = t;
          best_tri = ground_tri;
        }
      }
      for (const Obj& o : s.objs) {
        if (o.kind == Kind::Ground) continue;
        if (!ray_aabb(origin, inv_d, o.lo, o.hi, best)) continue;
        for (int i = o.tri_begin; i < o.tri_end; ++i) {
          const double t = ray_tri(origin, d, s.tris[static_cast<size_t>(i)]);
          if (t < best) {
            best = t;
            best_tri = i;
          }
        }
      }
      if (best_tri < 0) continue;
      const Vector3d X = origin + best * d;
      const Surface sf =
          surface_at(s, s.tris[static_cast<size_t>(best_tri)], X, static_cast<float>(best * dn * 0.003));
      const Vector3d pv = dv * best;
      out.push_back(static_cast<float>(pv.x()));
      out.push_back(static_cast<float>(pv.y()));
      out.push_back(static_cast<float>(pv.z()));
      out.push_back(std::min(1.f, std::max(0.f, sf.reflectance)));
    }
  }
  return out;
}

}  // namespace snvc::synth
