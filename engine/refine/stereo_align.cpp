#include "snvc/refine/stereo_align.hpp"

#include <algorithm>
#include <chrono>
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
      !(o.window_per_m >= 0) || !std::isfinite(o.window_m))
    throw Error("stereo alignment: options out of range (band 0 <= lo < hi <= 1, margin in [0, 0.5), positive "
                "stride, search and step, a finite window, window_per_m >= 0)");
}

std::vector<AlignedBox> StereoAligner::align(const cv::Mat& left_grey, const cv::Mat& right_grey,
                                             const kitti::Calib& calib, const std::vector<geometry::Box3d>& boxes,
                                             const std::vector<geometry::Box3d>& occluders) {
  if (left_grey.type() != CV_8UC1 || right_grey.type() != CV_8UC1 || left_grey.size() != right_grey.size() ||
      left_grey.empty())
    throw Error("stereo alignment: needs two 8-bit grey images of one size");
  const auto t0 = std::chrono::steady_clock::now();
  const Eigen::Vector3d C = camera_centre(calib.P[2]), C3 = camera_centre(calib.P[3]);
  const auto window = [&](double z) {
    return opt_.window_m > 0 ? std::min(opt_.search_m, opt_.window_m + opt_.window_per_m * std::max(z, 0.0))
                             : opt_.search_m;
  };
  std::vector<Cuboid> cubes;
  for (const auto& o : occluders) cubes.emplace_back(o);
  std::vector<AlignedBox> res(boxes.size());
  std::vector<float> pts, rows;
  std::vector<size_t> which;  // the boxes with enough points, in the order of rows
  for (size_t b = 0; b < boxes.size(); ++b) {
    const auto& box = boxes[b];
    const Eigen::Vector3d centre(box.x, box.y - box.h / 2, box.z);
    res[b].ray = (centre - C).normalized();
    auto p = visible_face_points(box, calib.P[2], opt_);
    const size_t unmasked = p.size();
    const double reach = (centre - C).norm() + std::hypot(box.l, box.w, box.h) / 2;  // no point is farther
    for (size_t k = 0; k < occluders.size(); ++k) {
      const auto& occ = occluders[k];
      // nearer than every point of the box, and not the same car
      if ((cubes[k].centre - C).norm() - std::hypot(occ.l, occ.w, occ.h) / 2 >= reach || !may_occlude(occ, box))
        continue;
      const Eigen::Vector3d from2 = cubes[k].Rt * (C - cubes[k].centre), from3 = cubes[k].Rt * (C3 - cubes[k].centre);
      std::erase_if(p, [&](const Eigen::Vector3d& q) {
        return cubes[k].hides(from2, C, q, opt_.occluder_clear_m) || cubes[k].hides(from3, C3, q, opt_.occluder_clear_m);
      });
    }
    res[b].points = p.size();
    res[b].hidden = unmasked >= opt_.min_points && p.size() < opt_.min_points;
    if (p.size() < opt_.min_points) continue;
    const size_t first = pts.size() / 4;
    if (first + p.size() >= (1u << 24)) throw Error("stereo alignment: more than 2^24 points in one frame");
    for (const auto& q : p) pts.insert(pts.end(), {float(q.x()), float(q.y()), float(q.z()), 0.0f});
    const auto& u = res[b].ray;
    rows.insert(rows.end(), {float(first), float(p.size()), 0, 0, float(u.x()), float(u.y()), float(u.z()), 0});
    which.push_back(b);
  }
  if (!which.empty()) {
    const int H = left_grey.rows, W = left_grey.cols;
    auto grey = [&](const cv::Mat& m, const char* name) {
      std::vector<float> v(static_cast<size_t>(W) * H);
      for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) v[static_cast<size_t>(y) * W + x] = m.at<uint8_t>(y, x);
      auto t = vk::Tensor::create(ctx_, {H, W}, name);
      t.upload(ctx_, v);
      return t;
    };
    ops::StereoCostGeometry g;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) g.P2[r * 4 + c] = calib.P[2](r, c), g.P3[r * 4 + c] = calib.P[3](r, c);
    g.offsets = static_cast<int>(std::lround(2 * opt_.search_m / opt_.step_m)) + 1;
    g.lam0 = -opt_.step_m * (g.offsets - 1) / 2;
    g.step = opt_.step_m;
    g.min_inside = opt_.min_inside;
    const auto tl = grey(left_grey, "align_left"), tr = grey(right_grey, "align_right");
    const auto tp = vk::Tensor::create(ctx_, {static_cast<int64_t>(pts.size() / 4), 4}, "align_points");
    const auto tb = vk::Tensor::create(ctx_, {static_cast<int64_t>(which.size()), 8}, "align_boxes");
    const auto tc = vk::Tensor::create(ctx_, {static_cast<int64_t>(which.size()), g.offsets}, "align_cost");
    tp.upload(ctx_, pts);
    tb.upload(ctx_, rows);
    vk::Recorder rec(ctx_);
    ops::stereo_cost(ctx_, rec, tl, tr, tp, tb, tc, g);
    rec.submit_and_wait();
    const auto cost = tc.download(ctx_);
    for (size_t i = 0; i < which.size(); ++i)
      if (const auto lam = best_offset(cost.data() + i * g.offsets, g.offsets, g.lam0, g.step,
                                       window(boxes[which[i]].z))) {
        res[which[i]].aligned = true;
        res[which[i]].offset = *lam;
      }
  }
  seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace snvc::refine
