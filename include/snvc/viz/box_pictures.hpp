// Pictures of 3D boxes a person can open: a bird's-eye view (camera x to the right, depth z up, 1 m = 12 px, a
// grid every 10 m, LiDAR points 0.4..3 m above the road in grey, the camera as a white dot, each box's footprint
// with a short line to its front) and the left image with the boxes projected (P2). Used by snvc draw and snvc
// detect.
#pragma once
#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "snvc/kitti/label.hpp"

namespace snvc::viz {

struct BoxSet {
  std::string name;    // legend text (empty: not in the legend)
  cv::Scalar colour;   // BGR
  std::vector<kitti::Object> boxes;
};

// The pixel of camera-frame ground point (x, z) in draw_bev's picture.
cv::Point2d bev_pixel(double x, double z, double range_x, double range_z);
cv::Mat draw_bev(const std::vector<BoxSet>& sets, const std::vector<Eigen::Vector3d>& lidar, double range_x,
                 double range_z, const std::string& id);
void draw_left(cv::Mat& img, const std::vector<BoxSet>& sets, const Eigen::Matrix<double, 3, 4>& P2);
// PNG-encodes img and writes it atomically (temporary file + rename); snvc::Error on failure.
void write_png(const std::string& path, const cv::Mat& img);

}  // namespace snvc::viz
