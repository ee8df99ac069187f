#include "snvc/detect/frame_input.hpp"

#include <algorithm>
#include <cmath>

#include "snvc/error.hpp"

namespace snvc::detect {

FrameInput prepare_frame(const model::MainConfig& cfg, const cv::Mat& left_bgr, const cv::Mat& right_bgr,
                         const kitti::Calib& calib, const std::string& what) {
  if (left_bgr.empty() || right_bgr.empty()) throw Error(what + ": empty image");
  if (left_bgr.size() != right_bgr.size())
    throw Error(what + ": left and right images differ in size (" + std::to_string(left_bgr.cols) + "x" +
                std::to_string(left_bgr.rows) + " vs " + std::to_string(right_bgr.cols) + "x" +
                std::to_string(right_bgr.rows) + ")");
  FrameInput f;
  f.width = left_bgr.cols, f.height = left_bgr.rows;
  const double s = cfg.image_scale;
  const int sw = static_cast<int>(std::lround(f.width * s)), sh = static_cast<int>(std::lround(f.height * s));
  f.crop_y0 = cfg.crop_rows > 0 ? std::max(0, sh - cfg.crop_rows) : 0;
  f.used_w = sw, f.used_h = sh - f.crop_y0;
  const int H = cfg.input_hw[0], W = cfg.input_hw[1];
  if (f.used_w > W || f.used_h > H)
    throw Error(what + ": the " + std::to_string(f.width) + "x" + std::to_string(f.height) + " image scaled by " +
                std::to_string(s) + " is " + std::to_string(f.used_w) + "x" + std::to_string(f.used_h) +
                ", larger than the network input " + std::to_string(W) + "x" + std::to_string(H));
  Eigen::Matrix<double, 3, 4> P = calib.P[2];
  P.row(0) *= s;
  P.row(1) *= s;
  P.row(1) -= f.crop_y0 * P.row(2);
  f.P2 = P;
  f.fub = P(0, 0) * std::abs(calib.baseline());  // |b|: the cameras may be swapped (flip augmentation)
  // Bilinear resize with source = destination / s (border clamped), then normalise and pad; the same arithmetic
  // as tools/snvc_ref/main_fixtures.py (double, then float).
  std::vector<int> x0(static_cast<size_t>(sw)), x1(x0.size()), y0(static_cast<size_t>(f.used_h)), y1(y0.size());
  std::vector<double> wx(x0.size()), wy(y0.size());
  for (int x = 0; x < sw; ++x) {
    const double src = std::min(x / s, f.width - 1.0);
    x0[static_cast<size_t>(x)] = static_cast<int>(std::floor(src));
    x1[static_cast<size_t>(x)] = std::min(x0[static_cast<size_t>(x)] + 1, f.width - 1);
    wx[static_cast<size_t>(x)] = src - x0[static_cast<size_t>(x)];
  }
  for (int y = 0; y < f.used_h; ++y) {
    const double src = std::min((y + f.crop_y0) / s, f.height - 1.0);
    y0[static_cast<size_t>(y)] = static_cast<int>(std::floor(src));
    y1[static_cast<size_t>(y)] = std::min(y0[static_cast<size_t>(y)] + 1, f.height - 1);
    wy[static_cast<size_t>(y)] = src - y0[static_cast<size_t>(y)];
  }
  auto prep = [&](const cv::Mat& bgr, std::vector<float>& out) {
    out.assign(static_cast<size_t>(3) * H * W, 0.0f);  // 0 = the mean colour after normalisation
    for (int y = 0; y < f.used_h; ++y) {
      const auto* r0 = bgr.ptr<cv::Vec3b>(y0[static_cast<size_t>(y)]);
      const auto* r1 = bgr.ptr<cv::Vec3b>(y1[static_cast<size_t>(y)]);
      const double b = wy[static_cast<size_t>(y)];
      for (int x = 0; x < f.used_w; ++x) {
        const int a0 = x0[static_cast<size_t>(x)], a1 = x1[static_cast<size_t>(x)];
        const double a = wx[static_cast<size_t>(x)];
        for (int c = 0; c < 3; ++c) {  // RGB planes from BGR pixels
          const int k = 2 - c;
          const double top = r0[a0][k] / 255.0 * (1 - a) + r0[a1][k] / 255.0 * a;
          const double bot = r1[a0][k] / 255.0 * (1 - a) + r1[a1][k] / 255.0 * a;
          out[(static_cast<size_t>(c) * H + y) * W + x] =
              static_cast<float>(((top * (1 - b) + bot * b) - cfg.img_mean[c]) / cfg.img_std[c]);
        }
      }
    }
  };
  prep(left_bgr, f.left);
  prep(right_bgr, f.right);
  return f;
}

}  // namespace snvc::detect
