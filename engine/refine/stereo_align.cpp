#include "snvc/refine/stereo_align.hpp"

#include <algorithm>
#include <chrono>
#include <functional>
#include <cmath>
#include <Eigen/Dense>

#include "snvc/error.hpp"
#include "snvc/ops/stereo_cost.hpp"
#include "snvc/vk/recorder.hpp"
#include "snvc/vk/tensor.hpp"

namespace snvc::refine {

Eigen::Vector3d camera_centre(const Eigen::Matrix<double, 3, 4>& P) {
  return -P.leftCols<3>().partialPivLu().solve(P.col(3));
}

namespace {

std::vector<Eigen::Vector3d> face_grid_points(const geometry::Box3d& box, const Eigen::Matrix<double, 3, 4>& P,
                                              const StereoAlignOptions& o, double stride) {
  const double c = std::cos(box.ry), s = std::sin(box.ry);
  Eigen::Matrix3d R;  // object -> camera; object x along l, z along w, y down
  R << c, 0, s, 0, 1, 0, -s, 0, c;
  const Eigen::Vector3d centre(box.x, box.y - box.h / 2, box.z);
  const Eigen::Vector3d C = camera_centre(P);
  const Eigen::Matrix3d Kinv = P.leftCols<3>().inverse();
  const double y_lo = box.h / 2 - o.band_hi * box.h, y_hi = box.h / 2 - o.band_lo * box.h;  // object y is down
  auto project = [&](const Eigen::Vector3d& p, double& u, double& v) {
    const Eigen::Vector3d q = P.leftCols<3>() * p + P.col(3);
    u = q.x() / q.z(), v = q.y() / q.z();
    return q.z() > 0.1;
  };
  std::vector<Eigen::Vector3d> out;
  const struct { int axis; double half, other; } faces[2] = {{0, box.l / 2, box.w / 2}, {2, box.w / 2, box.l / 2}};
  for (const auto& f : faces) {
    const int across = 2 - f.axis;
    for (const double sign : {1.0, -1.0}) {
      Eigen::Vector3d n_obj = Eigen::Vector3d::Zero();
      n_obj[f.axis] = sign;
      const Eigen::Vector3d normal = R * n_obj, face_centre = R * (n_obj * f.half) + centre;
      if (normal.dot(C - face_centre) <= 0) continue;  // faces away from the camera
      const double extent = f.other * (1 - 2 * o.margin);
      double umin = INFINITY, umax = -INFINITY, vmin = INFINITY, vmax = -INFINITY;
      bool in_front = true;
      for (const double a : {-extent, extent})
        for (const double yy : {y_lo, y_hi}) {
          Eigen::Vector3d q = n_obj * f.half;
          q[across] = a, q[1] = yy;
          double u, v;
          in_front = project(R * q + centre, u, v) && in_front;
          umin = std::min(umin, u), umax = std::max(umax, u), vmin = std::min(vmin, v), vmax = std::max(vmax, v);
        }
      if (!in_front) continue;
      // The pixel grid over the face's image box, as numpy's arange(floor(min), ceil(max) + 1, stride).
      auto grid = [&](double lo, double hi) {
        const double start = std::floor(lo), stop = std::ceil(hi) + 1;
        std::vector<double> g;
        for (int64_t i = 0; start + static_cast<double>(i) * stride < stop; ++i)
          g.push_back(start + static_cast<double>(i) * stride);
        return g;
      };
      std::vector<double> us = grid(umin, umax), vs = grid(vmin, vmax);
      if (static_cast<double>(us.size()) * static_cast<double>(vs.size()) > o.max_points_per_face) {
        const double k = std::sqrt(static_cast<double>(us.size()) * static_cast<double>(vs.size()) / o.max_points_per_face);
        auto linspace = [](double lo, double hi, size_t n) {
          std::vector<double> g(n);
          for (size_t i = 0; i < n; ++i) g[i] = lo + (hi - lo) * static_cast<double>(i) / static_cast<double>(n - 1);
          return g;
        };
        us = linspace(umin, umax, std::max<size_t>(2, static_cast<size_t>(static_cast<double>(us.size()) / k)));
        vs = linspace(vmin, vmax, std::max<size_t>(2, static_cast<size_t>(static_cast<double>(vs.size()) / k)));
      }
      const double num = normal.dot(face_centre - C);
      for (const double v : vs)
        for (const double u : us) {
          const Eigen::Vector3d ray = Kinv * Eigen::Vector3d(u, v, 1);
          const double den = ray.dot(normal);
          if (den == 0) continue;
          const double t = num / den;
          if (!(t > 0)) continue;
          const Eigen::Vector3d hit = C + t * ray;
          const Eigen::Vector3d q = R.transpose() * (hit - centre);
          if (std::abs(q[across]) <= extent && q[1] >= y_lo && q[1] <= y_hi) out.push_back(hit);
        }
    }
  }
  return out;
}

}  // namespace

std::vector<Eigen::Vector3d> visible_face_points(const geometry::Box3d& box, const Eigen::Matrix<double, 3, 4>& P,
                                                 const StereoAlignOptions& o) {
  auto pts = face_grid_points(box, P, o, o.stride_px);
  if (o.max_points && pts.size() > o.max_points)
    pts = face_grid_points(box, P, o, o.stride_px * std::sqrt(static_cast<double>(pts.size()) / o.max_points));
  return pts;
}

namespace {

// A cuboid in its own frame, for many segment tests: p_box = Rt (p - centre).
struct Cuboid {
  Eigen::Matrix3d Rt;
  Eigen::Vector3d centre, half;
  explicit Cuboid(const geometry::Box3d& b) : centre(b.x, b.y - b.h / 2, b.z), half(b.l / 2, b.h / 2, b.w / 2) {
    const double c = std::cos(b.ry), s = std::sin(b.ry);
    Rt << c, 0, -s, 0, 1, 0, s, 0, c;  // the transpose of face_grid_points' object -> camera rotation
  }
  // from_box: the segment's start in the box frame (Rt (from - centre)).
  bool hides(const Eigen::Vector3d& from_box, const Eigen::Vector3d& from, const Eigen::Vector3d& point,
             double clear_m) const {
    const Eigen::Vector3d d = Rt * (point - from);
    const double len = d.norm();
    if (!(len > clear_m)) return false;
    double tn = 0, tf = 1 - clear_m / len;  // segment parameters; t = 1 is the point
    for (int a = 0; a < 3; ++a) {
      if (std::abs(d[a]) < 1e-12) {
        if (std::abs(from_box[a]) > half[a]) return false;
        continue;
      }
      const double t1 = (-half[a] - from_box[a]) / d[a], t2 = (half[a] - from_box[a]) / d[a];
      tn = std::max(tn, std::min(t1, t2)), tf = std::min(tf, std::max(t1, t2));
      if (tn > tf) return false;
    }
    return true;
  }
};

}  // namespace

bool hidden_by(const Eigen::Vector3d& from, const Eigen::Vector3d& point, const geometry::Box3d& b, double clear_m) {
  const Cuboid c(b);
  return c.hides(c.Rt * (from - c.centre), from, point, clear_m);
}

bool may_occlude(const geometry::Box3d& occluder, const geometry::Box3d& box) {
  return std::hypot(occluder.x - box.x, occluder.z - box.z) >
         (std::max(occluder.l, occluder.w) + std::max(box.l, box.w)) / 2;
}

std::optional<double> best_offset(const float* costs, int n, double lam0, double step, double max_abs) {
  // 1e-9: an offset on the window's edge is in, whatever the rounding of lam0 + i * step
  const auto candidate = [&](int i) { return costs[i] >= 0 && std::abs(lam0 + i * step) <= max_abs + 1e-9; };
  int k = -1;
  for (int i = 0; i < n; ++i)
    if (candidate(i) && (k < 0 || costs[i] < costs[k])) k = i;
  if (k < 0) return std::nullopt;
  double lam = lam0 + k * step;
  if (k > 0 && k < n - 1 && candidate(k - 1) && candidate(k + 1)) {
    const double a = costs[k - 1], b = costs[k], c = costs[k + 1], curv = a - 2 * b + c;
    if (curv > 0) lam += step * 0.5 * (a - c) / curv;
  }
  return lam;
}

geometry::Box3d AlignedBox::moved(const geometry::Box3d& b) const {
  geometry::Box3d m = b;
  m.x += offset * ray.x();
  m.z += offset * ray.z();
  return m;
}

StereoAligner::StereoAligner(vk::Context& ctx, const StereoAlignOptions& o) : ctx_(ctx), opt_(o) {
  if (!(o.band_lo >= 0 && o.band_lo < o.band_hi && o.band_hi <= 1) || !(o.margin >= 0 && o.margin < 0.5) ||
      !(o.stride_px > 0) || !(o.search_m > 0) || !(o.step_m > 0) || o.max_points_per_face < 4 ||
      !(o.window_per_m >= 0) || !std::isfinite(o.window_m) || !(o.follow_search_m > 0))
    throw Error("stereo alignment: options out of range (band 0 <= lo < hi <= 1, margin in [0, 0.5), positive "
                "stride, searches and step, a finite window, window_per_m >= 0)");
}

namespace {

vk::Tensor grey_tensor(vk::Context& ctx, const cv::Mat& m, const char* name) {
  const int H = m.rows, W = m.cols;
  std::vector<float> v(static_cast<size_t>(W) * H);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) v[static_cast<size_t>(y) * W + x] = m.at<uint8_t>(y, x);
  auto t = vk::Tensor::create(ctx, {H, W}, name);
  t.upload(ctx, v);
  return t;
}

void check_grey(const cv::Mat& a, const cv::Mat& b, const char* what) {
  if (a.type() != CV_8UC1 || b.type() != CV_8UC1 || a.size() != b.size() || a.empty())
    throw Error(std::string(what) + ": needs two 8-bit grey images of one size");
}

}  // namespace

std::vector<Eigen::Vector3d> StereoAligner::masked_points(const geometry::Box3d& box, const kitti::Calib& calib,
                                                          const std::vector<geometry::Box3d>& occluders,
                                                          bool both_cameras, size_t& unmasked) const {
  const Eigen::Vector3d C = camera_centre(calib.P[2]), C3 = camera_centre(calib.P[3]);
  const Eigen::Vector3d centre(box.x, box.y - box.h / 2, box.z);
  auto p = visible_face_points(box, calib.P[2], opt_);
  unmasked = p.size();
  const double reach = (centre - C).norm() + std::hypot(box.l, box.w, box.h) / 2;  // no point is farther
  for (const auto& occ : occluders) {
    const Cuboid cube(occ);
    // nearer than every point of the box, and not the same car
    if ((cube.centre - C).norm() - std::hypot(occ.l, occ.w, occ.h) / 2 >= reach || !may_occlude(occ, box)) continue;
    const Eigen::Vector3d from2 = cube.Rt * (C - cube.centre), from3 = cube.Rt * (C3 - cube.centre);
    std::erase_if(p, [&](const Eigen::Vector3d& q) {
      return cube.hides(from2, C, q, opt_.occluder_clear_m) ||
             (both_cameras && cube.hides(from3, C3, q, opt_.occluder_clear_m));
    });
  }
  return p;
}

void StereoAligner::CostBatch::add(size_t b, const std::vector<Eigen::Vector3d>& p, size_t unmasked,
                                   const Eigen::Vector3d& shift, const Eigen::Vector3d& d, size_t min_points,
                                   std::vector<AlignedBox>& res) {
  res[b].points = p.size();
  res[b].hidden = unmasked >= min_points && p.size() < min_points;
  if (p.size() < min_points) return;
  const size_t first = pts.size() / 4;
  if (first + p.size() >= (1u << 24)) throw Error("stereo alignment: more than 2^24 points in one frame");
  for (const auto& q : p)
    pts.insert(pts.end(), {float(q.x() + shift.x()), float(q.y() + shift.y()), float(q.z() + shift.z()), 0.0f});
  const auto& u = res[b].ray;
  rows.insert(rows.end(), {float(first), float(p.size()), 0, 0, float(u.x()), float(u.y()), float(u.z()), 0,
                           float(d.x()), float(d.y()), float(d.z()), 0});
  which.push_back(b);
}

void StereoAligner::solve(const cv::Mat& first, const cv::Mat& second, const Eigen::Matrix<double, 3, 4>& P_first,
                          const Eigen::Matrix<double, 3, 4>& P_second, const CostBatch& batch, double search_m,
                          bool second_fixed, const std::function<double(size_t)>& window,
                          std::vector<AlignedBox>& res) {
  if (batch.which.empty()) return;
  ops::StereoCostGeometry g;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) g.P2[r * 4 + c] = P_first(r, c), g.P3[r * 4 + c] = P_second(r, c);
  g.offsets = static_cast<int>(std::lround(2 * search_m / opt_.step_m)) + 1;
  g.lam0 = -opt_.step_m * (g.offsets - 1) / 2;
  g.step = opt_.step_m;
  g.min_inside = opt_.min_inside;
  g.second_fixed = second_fixed;
  const int64_t B = static_cast<int64_t>(batch.which.size());
  const auto ta = grey_tensor(ctx_, first, "align_first"), tb = grey_tensor(ctx_, second, "align_second");
  const auto tp = vk::Tensor::create(ctx_, {static_cast<int64_t>(batch.pts.size() / 4), 4}, "align_points");
  const auto tr = vk::Tensor::create(ctx_, {B, 12}, "align_boxes");
  const auto tc = vk::Tensor::create(ctx_, {B, g.offsets}, "align_cost");
  tp.upload(ctx_, batch.pts);
  tr.upload(ctx_, batch.rows);
  vk::Recorder rec(ctx_);
  ops::stereo_cost(ctx_, rec, ta, tb, tp, tr, tc, g);
  rec.submit_and_wait();
  const auto cost = tc.download(ctx_);
  for (size_t i = 0; i < batch.which.size(); ++i) {
    const size_t b = batch.which[i];
    if (const auto lam = best_offset(cost.data() + i * g.offsets, g.offsets, g.lam0, g.step, window(b))) {
      res[b].aligned = true;
      res[b].offset = *lam;
    }
  }
}

std::vector<AlignedBox> StereoAligner::align(const cv::Mat& left_grey, const cv::Mat& right_grey,
                                             const kitti::Calib& calib, const std::vector<geometry::Box3d>& boxes,
                                             const std::vector<geometry::Box3d>& occluders) {
  check_grey(left_grey, right_grey, "stereo alignment");
  const auto t0 = std::chrono::steady_clock::now();
  const Eigen::Vector3d C = camera_centre(calib.P[2]);
  std::vector<AlignedBox> res(boxes.size());
  CostBatch batch;
  for (size_t b = 0; b < boxes.size(); ++b) {
    const auto& box = boxes[b];
    res[b].ray = (Eigen::Vector3d(box.x, box.y - box.h / 2, box.z) - C).normalized();
    size_t unmasked = 0;
    const auto p = masked_points(box, calib, occluders, true, unmasked);
    batch.add(b, p, unmasked, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), opt_.min_points, res);
  }
  // offsets within about twice M's depth error at the box's depth (StereoAlignOptions::window_m)
  const auto window = [&](size_t b) {
    return opt_.window_m > 0 ? std::min(opt_.search_m, opt_.window_m + opt_.window_per_m * std::max(boxes[b].z, 0.0))
                             : opt_.search_m;
  };
  solve(left_grey, right_grey, calib.P[2], calib.P[3], batch, opt_.search_m, false, window, res);
  seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

std::vector<AlignedBox> StereoAligner::follow(const cv::Mat& left_grey, const cv::Mat& previous_left_grey,
                                              const kitti::Calib& calib, const std::vector<geometry::Box3d>& now,
                                              const std::vector<geometry::Box3d>& before,
                                              const std::vector<geometry::Box3d>& occluders_before) {
  check_grey(left_grey, previous_left_grey, "temporal alignment");
  if (now.size() != before.size()) throw Error("temporal alignment: needs one previous box per box");
  const auto t0 = std::chrono::steady_clock::now();
  const Eigen::Vector3d C = camera_centre(calib.P[2]);
  std::vector<AlignedBox> res(now.size());
  CostBatch batch;
  for (size_t b = 0; b < now.size(); ++b) {
    const Eigen::Vector3d centre(now[b].x, now[b].y - now[b].h / 2, now[b].z);
    const Eigen::Vector3d ray = (centre - C).normalized();
    res[b].ray = Eigen::Vector3d(-ray.z(), 0, ray.x()).normalized();  // horizontal, across the ray
    size_t unmasked = 0;
    const auto p = masked_points(before[b], calib, occluders_before, false, unmasked);
    // The points move with the car: q_i = p_i + m + offset * across (this frame), r_i = q_i - m (the previous one).
    const Eigen::Vector3d m(now[b].x - before[b].x, now[b].y - before[b].y, now[b].z - before[b].z);
    batch.add(b, p, unmasked, m, -m, opt_.min_points, res);
  }
  const double search = opt_.follow_search_m;
  solve(left_grey, previous_left_grey, calib.P[2], calib.P[2], batch, search, true, [&](size_t) { return search; },
        res);
  seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace snvc::refine
