#include "snvc/geometry/roi.hpp"

#include "snvc/util/image_io.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "snvc/error.hpp"

namespace snvc::geometry {

Box3d box_of(const kitti::Object& o) { return {o.h, o.w, o.l, o.x, o.y, o.z, o.ry}; }


Eigen::Vector3d roi_centre(const Box3d& b) { return {b.x, b.y - b.h / 2, b.z}; }

Eigen::Matrix3d roi_basis(double ry) {
  const double s = std::sin(ry), c = std::cos(ry);
  Eigen::Matrix3d B;
  B << -s, 0, c,  //
      0, 1, 0,    //
      -c, 0, -s;
  return B;
}

std::array<Eigen::Vector3d, 9> box_points(const Box3d& b) {
  // Object frame: x along the length, y down from the bottom centre, z along the width
  // (docs/spec/va_model.md §4.3 table).
  const double l2 = b.l / 2, w2 = b.w / 2;
  const double xo[9] = {0, l2, l2, l2, l2, -l2, -l2, -l2, -l2};
  const double yo[9] = {-b.h / 2, -b.h, 0, -b.h, 0, -b.h, 0, -b.h, 0};
  const double zo[9] = {0, w2, w2, -w2, -w2, w2, w2, -w2, -w2};
  const double s = std::sin(b.ry), c = std::cos(b.ry);
  std::array<Eigen::Vector3d, 9> out;
  for (int p = 0; p < 9; ++p)
    out[p] = Eigen::Vector3d(c * xo[p] + s * zo[p] + b.x, yo[p] + b.y, -s * xo[p] + c * zo[p] + b.z);
  return out;
}

Box3d crop_cuboid(const Box3d& b, const model::Config& cfg) {
  const Eigen::Vector3d c = roi_centre(b);
  Box3d q;
  q.h = cfg.grid_range[0], q.w = cfg.grid_range[1], q.l = cfg.grid_range[2];
  q.x = c.x(), q.y = c.y() + q.h / 2, q.z = c.z(), q.ry = b.ry;
  return q;
}

double linspace_at(double lo, double hi, int n, int i) {
  if (n == 1) return lo;
  if (i == n - 1) return hi;
  return lo + i * ((hi - lo) / (n - 1));
}

Eigen::Vector3d grid_point(const Box3d& b, const model::Config& cfg, int i, int j, int k) {
  const Eigen::Matrix3d B = roi_basis(b.ry);
  const double xj = linspace_at(cfg.x_range[0], cfg.x_range[1], cfg.grid[1], j);
  const double yi = linspace_at(cfg.y_range[0], cfg.y_range[1], cfg.grid[0], i);
  const double zk = linspace_at(cfg.z_range[0], cfg.z_range[1], cfg.grid[2], k);
  return roi_centre(b) + B * Eigen::Vector3d(xj, yi, zk);
}

void gv_grid(const Box3d& b, const model::Config& cfg, const VolumeRange& gv, float* out) {
  for (int i = 0; i < cfg.grid[0]; ++i)
    for (int j = 0; j < cfg.grid[1]; ++j)
      for (int k = 0; k < cfg.grid[2]; ++k) {
        const Eigen::Vector3d p = grid_point(b, cfg, i, j, k);
        *out++ = static_cast<float>(2 * (p.x() - gv.x[0]) / (gv.x[1] - gv.x[0]) - 1);
        *out++ = static_cast<float>(2 * (gv.y[1] - p.y()) / (gv.y[1] - gv.y[0]) - 1);
        *out++ = static_cast<float>(2 * (gv.z[1] - p.z()) / (gv.z[1] - gv.z[0]) - 1);
      }
}

Projected project(const Mat34& P, const Eigen::Vector3d& X) {
  const Eigen::Vector3d h = P.leftCols<3>() * X + P.col(3);
  return {Eigen::Vector2d(h.x() / h.z(), h.y() / h.z()), h.z()};
}

cv::Mat CropAffine::matrix() const {
  cv::Mat out(2, 3, CV_64F);
  for (int k = 0; k < 6; ++k) out.at<double>(k / 3, k % 3) = m[k];
  return out;
}

Eigen::Vector2d CropAffine::inverse(const Eigen::Vector2d& xy) const {
  const double det = m[0] * m[4] - m[1] * m[3];
  const double x = xy.x() - m[2], y = xy.y() - m[5];
  return {(m[4] * x - m[1] * y) / det, (m[0] * y - m[3] * x) / det};
}

CropAffine crop_affine(const std::vector<Eigen::Vector2d>& uv, int out_w, int out_h, double enlarge) {
  double u0 = std::numeric_limits<double>::infinity(), v0 = u0, u1 = -u0, v1 = -u0;
  for (const auto& p : uv) {
    u0 = std::min(u0, p.x()), u1 = std::max(u1, p.x());
    v0 = std::min(v0, p.y()), v1 = std::max(v1, p.y());
  }
  const double cu = (u0 + u1) / 2, cv = (v0 + v1) / 2;
  double sw = enlarge * (u1 - u0), sh = enlarge * (v1 - v0);
  const double r = static_cast<double>(out_h) / out_w;
  if (sh / sw > r) {
    sw = sh / r;
  } else {
    sh = sw * r;
  }
  if (!(sw > 0) || !std::isfinite(sw)) throw Error("crop affine: the projected points have no extent");
  // The official construction, float for float: the points are float32 (rounded from float64 sums), the third
  // point of each triple is computed in float32, the 6x6 system is solved by OpenCV in double.
  auto third = [](const cv::Point2f& a, const cv::Point2f& b) {
    const float dx = a.x - b.x, dy = a.y - b.y;
    return cv::Point2f(b.x - dy, b.y + dx);
  };
  cv::Point2f src[3], dst[3];
  src[0] = cv::Point2f(static_cast<float>(cu), static_cast<float>(cv));
  src[1] = cv::Point2f(static_cast<float>(cu + 0.0), static_cast<float>(cv + sw * -0.5));
  src[2] = third(src[0], src[1]);
  dst[0] = cv::Point2f(static_cast<float>(out_w * 0.5), static_cast<float>(out_h * 0.5));
  dst[1] = cv::Point2f(dst[0].x + 0.0f, dst[0].y + static_cast<float>(out_w * -0.5));
  dst[2] = third(dst[0], dst[1]);
  const cv::Mat t = cv::getAffineTransform(src, dst);
  CropAffine a;
  for (int k = 0; k < 6; ++k) a.m[k] = t.at<double>(k / 3, k % 3);
  return a;
}

ViewGeometry view_geometry(const Box3d& b, const model::Config& cfg, const Mat34& P) {
  ViewGeometry g;
  const auto pts = box_points(crop_cuboid(b, cfg));
  std::vector<Eigen::Vector2d> uv(9);
  g.min_depth = std::numeric_limits<double>::infinity();
  for (int p = 0; p < 9; ++p) {
    g.cuboid[p] = project(P, pts[p]);
    uv[p] = g.cuboid[p].uv;
    g.min_depth = std::min(g.min_depth, g.cuboid[p].depth);
  }
  // The grid's own extent too (it lies inside the cuboid for the usual configs, grid_range = the ranges'
  // extents).
  const Eigen::Matrix3d B = roi_basis(b.ry);
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d loc(cfg.x_range[k & 1], cfg.y_range[(k >> 1) & 1], cfg.z_range[(k >> 2) & 1]);
    g.min_depth = std::min(g.min_depth, project(P, roi_centre(b) + B * loc).depth);
  }
  g.bbox = {uv[0].x(), uv[0].y(), uv[0].x(), uv[0].y()};
  for (const auto& p : uv) {
    g.bbox[0] = std::min(g.bbox[0], p.x()), g.bbox[1] = std::min(g.bbox[1], p.y());
    g.bbox[2] = std::max(g.bbox[2], p.x()), g.bbox[3] = std::max(g.bbox[3], p.y());
  }
  g.projectable = std::isfinite(g.min_depth) && std::isfinite(g.bbox[0]) && std::isfinite(g.bbox[1]) &&
                  std::isfinite(g.bbox[2]) && std::isfinite(g.bbox[3]) && g.bbox[2] > g.bbox[0] &&
                  g.bbox[3] > g.bbox[1] && std::isfinite(1.1 * (g.bbox[2] - g.bbox[0])) &&
                  std::isfinite(1.1 * (g.bbox[3] - g.bbox[1]));
  if (g.projectable && g.min_depth >= kMinDepth) g.affine = crop_affine(uv, cfg.crop, cfg.crop);
  return g;
}

ViewStatus check_view(const ViewGeometry& g, int image_width, int image_height) {
  if (g.min_depth < kMinDepth) return ViewStatus::kBehindCamera;
  if (!g.projectable || !(g.min_depth >= kMinDepth)) return ViewStatus::kNotProjectable;
  const bool overlap =
      g.bbox[2] >= 0 && g.bbox[0] < image_width && g.bbox[3] >= 0 && g.bbox[1] < image_height;
  return overlap ? ViewStatus::kOk : ViewStatus::kOutsideImage;
}

const char* view_status_name(ViewStatus s) {
  switch (s) {
    case ViewStatus::kOk:
      return "ok";
    case ViewStatus::kBehindCamera:
      return "behind the camera";
    case ViewStatus::kOutsideImage:
      return "outside the image";
    case ViewStatus::kNotProjectable:
      return "not projectable (its coordinates overflow the projection)";
  }
  return "?";
}

void grid_coordinates(const Box3d& b, const model::Config& cfg, const Mat34& P, const CropAffine& M,
                      float* out) {
  const int nh = cfg.grid[0], nw = cfg.grid[1], nl = cfg.grid[2];
  const Eigen::Matrix3d B = roi_basis(b.ry);
  const Eigen::Vector3d c = roi_centre(b);
  const Eigen::Matrix3d PB = P.leftCols<3>() * B;
  const Eigen::Vector3d Pc = P.leftCols<3>() * c + P.col(3);
  std::vector<double> xs(nw), ys(nh), zs(nl);
  for (int j = 0; j < nw; ++j) xs[j] = linspace_at(cfg.x_range[0], cfg.x_range[1], nw, j);
  for (int i = 0; i < nh; ++i) ys[i] = linspace_at(cfg.y_range[0], cfg.y_range[1], nh, i);
  for (int k = 0; k < nl; ++k) zs[k] = linspace_at(cfg.z_range[0], cfg.z_range[1], nl, k);
  const double S = cfg.crop;
  size_t p = 0;
  for (int i = 0; i < nh; ++i) {
    for (int j = 0; j < nw; ++j) {
      const Eigen::Vector3d base = Pc + PB.col(0) * xs[j] + PB.col(1) * ys[i];
      for (int k = 0; k < nl; ++k, ++p) {
        const Eigen::Vector3d h = base + PB.col(2) * zs[k];
        const double u = h.x() / h.z(), v = h.y() / h.z();
        const double xc = M.m[0] * u + M.m[1] * v + M.m[2], yc = M.m[3] * u + M.m[4] * v + M.m[5];
        out[2 * p] = static_cast<float>(xc / S * 2 - 1);
        out[2 * p + 1] = static_cast<float>(yc / S * 2 - 1);
      }
    }
  }
}

cv::Mat crop_image(const cv::Mat& rgb, const CropAffine& M, int size) {
  // OpenCV's warpAffine asserts sides below SHRT_MAX inside a parallel region, where the exception cannot be caught:
  // it terminates the process (found by tools/fuzz image_crop). Refuse such an image here instead.
  if (rgb.cols > util::kMaxImageSide || rgb.rows > util::kMaxImageSide)
    throw Error("the image is " + std::to_string(rgb.cols) + "x" + std::to_string(rgb.rows) +
                " pixels: the crop (OpenCV's warpAffine) takes at most " + std::to_string(util::kMaxImageSide) +
                " per side");
  cv::Mat out;
  cv::warpAffine(rgb, out, M.matrix(), cv::Size(size, size), cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                 cv::Scalar());
  return out;
}

void normalise_crop(const cv::Mat& crop_rgb, const model::Config& cfg, float* out) {
  const int S = crop_rgb.rows, W = crop_rgb.cols;
  const size_t plane = static_cast<size_t>(S) * W;
  float mean[3], sd[3];
  for (int c = 0; c < 3; ++c)
    mean[c] = static_cast<float>(cfg.img_mean[c]), sd[c] = static_cast<float>(cfg.img_std[c]);
  for (int y = 0; y < S; ++y) {
    const uint8_t* row = crop_rgb.ptr<uint8_t>(y);
    for (int x = 0; x < W; ++x) {
      for (int c = 0; c < 3; ++c)
        out[c * plane + static_cast<size_t>(y) * W + x] = (row[3 * x + c] / 255.0f - mean[c]) / sd[c];
    }
  }
}

}  // namespace snvc::geometry
