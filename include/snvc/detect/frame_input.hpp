// M's input for one stereo frame: the images resized by image_scale, the bottom crop_rows rows kept, normalised and
// zero-padded right/bottom to input_hw, with the projection of the network input (snvc::Detector's first step).
#pragma once
#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "snvc/kitti/calib.hpp"
#include "snvc/model/main_config.hpp"

namespace snvc::detect {

// One frame as the network sees it.
struct FrameInput {
  std::vector<float> left, right;     // [3, H, W] normalised RGB, zero-padded (H, W = cfg.input_hw)
  Eigen::Matrix<double, 3, 4> P2;     // projection of the network input: diag(s, s, 1) * P2, minus the crop rows
  double fub = 0;                     // f_u * baseline of the network input (pixels * metres)
  int width = 0, height = 0;          // original image size
  int used_w = 0, used_h = 0;         // the scaled, cropped image inside the padded input
  int crop_y0 = 0;                    // rows of the scaled image removed at the top
};

// left_bgr, right_bgr: 8-bit BGR images as OpenCV reads them (equal sizes). The resize is bilinear with source
// pixel = destination pixel / s (border clamped), so that P2's rows 0-1 scale exactly by s; the same arithmetic as
// tools/snvc_ref/main_fixtures.py. Throws snvc::Error if the scaled, cropped image does not fit cfg.input_hw.
FrameInput prepare_frame(const model::MainConfig& cfg, const cv::Mat& left_bgr, const cv::Mat& right_bgr,
                         const kitti::Calib& calib, const std::string& what);

}  // namespace snvc::detect
