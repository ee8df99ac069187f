#include "snvc/viz/box_pictures.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>

#include "snvc/error.hpp"
#include "snvc/geometry/roi.hpp"
#include "snvc/util/file_io.hpp"

namespace snvc::viz {

namespace {


// Box points 1..8 of geometry::box_points (docs/spec/va_model.md §4.3): 1 FLT 2 FLB 3 FRT 4 FRB
// 5 RLT 6 RLB 7 RRT 8 RRB.
constexpr int kEdges[12][2] = {{1, 3}, {3, 7}, {7, 5}, {5, 1}, {2, 4}, {4, 8},
                               {8, 6}, {6, 2}, {1, 2}, {3, 4}, {5, 6}, {7, 8}};

}  // namespace

cv::Point2d bev_pixel(double x, double z, double range_x, double range_z) {
  constexpr double kPx = 12.0;
  return {(x + range_x) * kPx, std::lround(range_z * kPx) - z * kPx};
}

cv::Mat draw_bev(const std::vector<BoxSet>& sets,
                 const std::vector<Eigen::Vector3d>& lidar, double range_x, double range_z, const std::string& id) {
  constexpr double kPx = 12.0;
  const int W = static_cast<int>(std::lround(2 * range_x * kPx)), H = static_cast<int>(std::lround(range_z * kPx));
  cv::Mat img(H + 40, W, CV_8UC3, cv::Scalar(30, 30, 30));
  auto px = [&](double x, double z) { return bev_pixel(x, z, range_x, range_z); };
  for (double x = -std::floor(range_x / 10) * 10; x <= range_x; x += 10)
    cv::line(img, px(x, 0), px(x, range_z), cv::Scalar(60, 60, 60), 1);
  for (double z = 0; z <= range_z; z += 10) {
    cv::line(img, px(-range_x, z), px(range_x, z), cv::Scalar(60, 60, 60), 1);
    cv::putText(img, std::to_string(static_cast<int>(z)) + " m", px(-range_x, z) + cv::Point2d(3, -3),
                cv::FONT_HERSHEY_SIMPLEX, 0.35, cv::Scalar(140, 140, 140), 1, cv::LINE_AA);
  }
  for (const auto& p : lidar) {
    if (p.y() > 1.2 || p.y() < -1.5) continue;  // camera y points down: keep roughly 0.4..3 m above the road
    const cv::Point2d q = px(p.x(), p.z());
    if (q.x >= 0 && q.y >= 0 && q.x < W && q.y < H) img.at<cv::Vec3b>(cv::Point(q)) = cv::Vec3b(110, 110, 110);
  }
  cv::circle(img, px(0, 0), 4, cv::Scalar(255, 255, 255), -1);
  for (const auto& set : sets)
    for (const auto& o : set.boxes) {
      const auto pts = geometry::box_points(geometry::box_of(o));
      std::vector<cv::Point> quad;
      for (int k : {2, 4, 8, 6}) quad.emplace_back(px(pts[static_cast<size_t>(k)].x(), pts[static_cast<size_t>(k)].z()));
      cv::polylines(img, quad, true, set.colour, 1, cv::LINE_AA);
      const Eigen::Vector3d front = 0.5 * (pts[2] + pts[4]);
      cv::line(img, px(o.x, o.z), px(front.x(), front.z()), set.colour, 1, cv::LINE_AA);
    }
  int x = 8;
  cv::putText(img, id, cv::Point(x, H + 26), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  x += 80;
  for (const auto& set : sets) {
    if (set.name.empty()) continue;
    cv::rectangle(img, cv::Rect(x, H + 14, 14, 14), set.colour, -1);
    const std::string t = set.name + " (" + std::to_string(set.boxes.size()) + ")";
    cv::putText(img, t, cv::Point(x + 20, H + 26), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(230, 230, 230), 1,
                cv::LINE_AA);
    x += 40 + 9 * static_cast<int>(t.size());
  }
  return img;
}

void draw_left(cv::Mat& img, const std::vector<BoxSet>& sets,
               const Eigen::Matrix<double, 3, 4>& P2) {
  for (const auto& set : sets)
    for (const auto& o : set.boxes) {
      const auto pts = geometry::box_points(geometry::box_of(o));
      std::vector<cv::Point2d> uv(9);
      bool front = true;
      for (size_t k = 0; k < 9; ++k) {
        const Eigen::Vector3d q = P2.leftCols<3>() * pts[k] + P2.col(3);
        front = front && q.z() > 0.1;
        uv[k] = cv::Point2d(q.x() / q.z(), q.y() / q.z());
      }
      if (!front) continue;
      for (const auto& e : kEdges)
        cv::line(img, uv[static_cast<size_t>(e[0])], uv[static_cast<size_t>(e[1])], set.colour, 1, cv::LINE_AA);
      cv::line(img, uv[1], uv[4], set.colour, 1, cv::LINE_AA);  // a cross on the front face
      cv::line(img, uv[2], uv[3], set.colour, 1, cv::LINE_AA);
    }
}

void write_png(const std::string& path, const cv::Mat& img) {
  std::vector<unsigned char> buf;
  if (!cv::imencode(".png", img, buf)) throw Error("cannot encode " + path);
  util::write_atomically(path, std::string(buf.begin(), buf.end()));
}

}  // namespace snvc::viz
