#include "folders/refine_dump.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "snvc/error.hpp"

namespace snvc::refine {

namespace {

constexpr int kShift = 4;  // sub-pixel bits for cv::line

cv::Point fixed(const Eigen::Vector2d& p) {
  return {static_cast<int>(std::lround(p.x() * (1 << kShift))),
          static_cast<int>(std::lround(p.y() * (1 << kShift)))};
}

void write_png(const std::string& path, const cv::Mat& img) {
  if (!cv::imwrite(path, img)) throw InputError(path, 0, "cannot write the dump image");
}

// The 8 corners of a box given as the 9 points of docs/spec/va_model.md §4.3 (index 0, the centre, unused): the
// 12 edges and a front cross.
const int kBoxEdges[][2] = {{1, 2}, {3, 4}, {5, 6}, {7, 8}, {1, 3}, {3, 7}, {7, 5},
                            {5, 1}, {2, 4}, {4, 8}, {8, 6}, {6, 2}, {1, 4}, {2, 3}};

void draw_view(const std::string& path, const DumpInput& d, int v) {
  const int S = d.cfg.crop;
  const int k = std::max(1, (256 + S - 1) / S);
  cv::Mat img;
  cv::resize(d.crop[v], img, cv::Size(S * k, S * k), 0, 0, cv::INTER_NEAREST);
  cv::cvtColor(img, img, cv::COLOR_RGB2BGR);
  const auto& M = d.view[v].affine;
  auto to_img = [&](const Eigen::Vector3d& X) {
    const Eigen::Vector2d xy = M.apply(geometry::project(d.P[v], X).uv);
    return fixed(Eigen::Vector2d((xy.x() + 0.5) * k - 0.5, (xy.y() + 0.5) * k - 0.5));
  };
  // RoI: the extent of the grid points (x_range, y_range, z_range in the local frame).
  const Eigen::Matrix3d B = geometry::roi_basis(d.box.ry);
  const Eigen::Vector3d c = geometry::roi_centre(d.box);
  cv::Point roi[8];
  for (int b = 0; b < 8; ++b) {
    const Eigen::Vector3d loc(d.cfg.x_range[b & 1], d.cfg.y_range[(b >> 1) & 1], d.cfg.z_range[(b >> 2) & 1]);
    roi[b] = to_img(c + B * loc);
  }
  for (int a = 0; a < 8; ++a)
    for (int b = a + 1; b < 8; ++b)
      if (__builtin_popcount(a ^ b) == 1)
        cv::line(img, roi[a], roi[b], cv::Scalar(0, 220, 0), 1, cv::LINE_AA, kShift);
  auto draw_box = [&](const geometry::Box3d& box, const cv::Scalar& colour) {
    const auto pts = geometry::box_points(box);
    for (const auto& e : kBoxEdges)
      cv::line(img, to_img(pts[e[0]]), to_img(pts[e[1]]), colour, 1, cv::LINE_AA, kShift);
  };
  draw_box(d.box, cv::Scalar(0, 230, 255));
  if (d.result.kept) {
    geometry::Box3d r = d.box;
    r.x = d.result.x, r.z = d.result.z, r.ry = d.result.ry;
    draw_box(r, cv::Scalar(0, 0, 255));
  }
  cv::putText(img, v == 0 ? "left" : "right", cv::Point(4, 14), cv::FONT_HERSHEY_SIMPLEX, 0.45,
              cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  write_png(path, img);
}

void draw_parts(const std::string& path, const DumpInput& d) {
  const int nl = d.cfg.grid[2], nw = d.cfg.grid[1];
  const int t = std::max(1, (192 + nl - 1) / nl);
  const int tw = nw * t, th = nl * t, gap = 4, head = 30;
  cv::Mat canvas(3 * (th + head + gap) + gap, 3 * (tw + gap) + gap, CV_8UC3, cv::Scalar(40, 40, 40));
  for (int p = 0; p < 9; ++p) {
    cv::Mat m(nl, nw, CV_32F, const_cast<float*>(d.ncf + static_cast<size_t>(p) * nl * nw));
    double lo, hi;
    cv::minMaxLoc(m, &lo, &hi);
    cv::Mat u8, col, big;
    m.convertTo(u8, CV_8U, hi > lo ? 255.0 / (hi - lo) : 0.0, hi > lo ? -lo * 255.0 / (hi - lo) : 0.0);
    cv::applyColorMap(u8, col, cv::COLORMAP_JET);
    cv::resize(col, big, cv::Size(tw, th), 0, 0, cv::INTER_NEAREST);
    const int x0 = gap + (p % 3) * (tw + gap), y0 = gap + (p / 3) * (th + head + gap);
    big.copyTo(canvas(cv::Rect(x0, y0 + head, tw, th)));
    const double px = d.coords[2 * p] * (nw - 1), pz = d.coords[2 * p + 1] * (nl - 1);
    const Eigen::Vector2d q(x0 + (px + 0.5) * t - 0.5, y0 + head + (pz + 0.5) * t - 0.5);
    const double r = 5;
    cv::line(canvas, fixed(q - Eigen::Vector2d(r, r)), fixed(q + Eigen::Vector2d(r, r)),
             cv::Scalar(255, 255, 255), 2, cv::LINE_AA, kShift);
    cv::line(canvas, fixed(q - Eigen::Vector2d(r, -r)), fixed(q + Eigen::Vector2d(r, -r)),
             cv::Scalar(255, 255, 255), 2, cv::LINE_AA, kShift);
    char label[2][64];
    std::snprintf(label[0], sizeof label[0], "part %d  conf %.3g", p, d.result.conf[p]);
    std::snprintf(label[1], sizeof label[1], "map %.3g .. %.3g", lo, hi);
    for (int k = 0; k < 2; ++k)
      cv::putText(canvas, label[k], cv::Point(x0, y0 + 11 + 13 * k), cv::FONT_HERSHEY_SIMPLEX, 0.35,
                  cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  }
  write_png(path, canvas);
}

}  // namespace

void dump_proposal(const std::string& stem, const DumpInput& d) {
  draw_view(stem + "_left.png", d, 0);
  draw_view(stem + "_right.png", d, 1);
  draw_parts(stem + "_parts.png", d);
}

}  // namespace snvc::refine
