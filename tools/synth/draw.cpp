#include "draw.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "generator.hpp"
#include "snvc/error.hpp"
#include "snvc/kitti/calib.hpp"
#include "snvc/kitti/label.hpp"
#include "snvc/kitti/velodyne.hpp"

namespace snvc::synth {

namespace fs = std::filesystem;

cv::Mat draw_frame(const std::string& split_dir, int id, bool lidar) {
  char name[16];
  std::snprintf(name, sizeof name, "%06d", id);
  const fs::path root(split_dir);
  const fs::path img_path = root / "image_2" / (std::string(name) + ".png");
  cv::Mat img = cv::imread(img_path.string(), cv::IMREAD_COLOR);
  if (img.empty()) throw Error("cannot read image " + img_path.string());
  const kitti::Calib calib = kitti::read_calib_file((root / "calib" / (std::string(name) + ".txt")).string());
  const auto& P2 = calib.P[2];
  if (lidar) {
    const fs::path vp = root / "velodyne" / (std::string(name) + ".bin");
    for (const Eigen::Vector3d& X : kitti::read_velodyne_rect(vp.string(), calib)) {
      if (X.z() < 1) continue;
      const Eigen::Vector3d q = P2.leftCols<3>() * X + P2.col(3);
      const int u = static_cast<int>(std::lround(q.x() / q.z())),
                w = static_cast<int>(std::lround(q.y() / q.z()));
      if (u < 0 || w < 0 || u >= img.cols || w >= img.rows) continue;
      const double k = std::clamp(std::log(X.z()) / std::log(80.0), 0.0, 1.0);
      cv::Mat c1(1, 1, CV_8UC1, cv::Scalar(static_cast<int>(255 * (1 - k)))), c3;
      cv::applyColorMap(c1, c3, cv::COLORMAP_JET);
      img.at<cv::Vec3b>(w, u) = c3.at<cv::Vec3b>(0, 0);
    }
  }
  const auto labels = kitti::read_label_file((root / "label_2" / (std::string(name) + ".txt")).string());
  const cv::Scalar occ_col[4] = {{60, 220, 60}, {0, 220, 255}, {0, 140, 255}, {60, 60, 230}};
  static const int edges[12][2] = {{0, 1}, {1, 2}, {2, 3}, {3, 0}, {4, 5}, {5, 6},
                                   {6, 7}, {7, 4}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};
  for (const auto& o : labels) {
    const cv::Point tl(static_cast<int>(o.box2d[0]), static_cast<int>(o.box2d[1]));
    const cv::Point br(static_cast<int>(o.box2d[2]), static_cast<int>(o.box2d[3]));
    if (o.type == "DontCare") {
      cv::rectangle(img, tl, br, cv::Scalar(160, 160, 160), 1, cv::LINE_AA);
      continue;
    }
    const int occ = std::clamp(o.occluded, 0, 3);
    cv::rectangle(img, tl, br, cv::Scalar(255, 200, 0), 1, cv::LINE_AA);
    const auto c = box_corners(o.h, o.w, o.l, o.x, o.y, o.z, o.ry);
    bool front = true;
    std::vector<cv::Point2d> p;
    for (const auto& X : c) {
      const Eigen::Vector3d q = P2.leftCols<3>() * X + P2.col(3);
      front = front && q.z() > 0.1;
      p.emplace_back(q.x() / q.z(), q.y() / q.z());
    }
    if (front)
      for (int e = 0; e < 12; ++e)
        cv::line(img, p[static_cast<size_t>(edges[e][0])], p[static_cast<size_t>(edges[e][1])], occ_col[occ],
                 e < 4 ? 2 : 1, cv::LINE_AA);
    char txt[64];
    std::snprintf(txt, sizeof txt, "%s o%d t%.2f %.0fm", o.type.c_str(), o.occluded, o.truncated, o.z);
    cv::putText(img, txt, cv::Point(tl.x, std::max(10, tl.y - 3)), cv::FONT_HERSHEY_SIMPLEX, 0.38,
                cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
    cv::putText(img, txt, cv::Point(tl.x, std::max(10, tl.y - 3)), cv::FONT_HERSHEY_SIMPLEX, 0.38,
                occ_col[occ], 1, cv::LINE_AA);
  }
  return img;
}

}  // namespace snvc::synth
