// ImageView <-> cv::Mat for the public API (engine/api/*.cpp).
#pragma once
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "snvc/error.hpp"
#include "snvc/snvc.hpp"
#include "snvc/util/image_io.hpp"

namespace snvc::api {

// The view as an OpenCV image in `want` order (a copy; the caller's memory is only read). `what` names it in errors.
inline cv::Mat to_mat(const ImageView& v, ImageView::Order want, const std::string& what) {
  if (!v.data) throw Error(what + ": no pixel data (ImageView::data is null)");
  if (v.width < 1 || v.height < 1)
    throw Error(what + ": image size " + std::to_string(v.width) + "x" + std::to_string(v.height) + " is empty");
  if (v.stride < 3 * static_cast<size_t>(v.width))
    throw Error(what + ": row stride " + std::to_string(v.stride) + " bytes is less than 3 * width = " +
                std::to_string(3 * static_cast<size_t>(v.width)));
  const cv::Mat wrapped(v.height, v.width, CV_8UC3, const_cast<uint8_t*>(v.data), v.stride);
  cv::Mat out;
  if (v.order == want)
    out = wrapped.clone();
  else
    cv::cvtColor(wrapped, out, cv::COLOR_RGB2BGR);  // the same swap both ways
  return out;
}

// Checks an OpenCV image the API takes: 8-bit, 3 channels, not empty.
inline void check_mat(const cv::Mat& m, const std::string& what) {
  if (m.empty()) throw Error(what + ": empty image");
  if (m.cols > util::kMaxImageSide || m.rows > util::kMaxImageSide)
    throw Error(what + ": " + std::to_string(m.cols) + "x" + std::to_string(m.rows) + " pixels; snvc takes at most " +
                std::to_string(util::kMaxImageSide) + " per side");
  if (m.type() != CV_8UC3)
    throw Error(what + ": needs an 8-bit 3-channel image (CV_8UC3), got type " + std::to_string(m.type()) + " with " +
                std::to_string(m.channels()) + " channel(s)");
}

inline void check_pair(const cv::Mat& l, const cv::Mat& r) {
  check_mat(l, "left image");
  check_mat(r, "right image");
  if (l.size() != r.size())
    throw Error("left and right images differ in size (" + std::to_string(l.cols) + "x" + std::to_string(l.rows) +
                " vs " + std::to_string(r.cols) + "x" + std::to_string(r.rows) + ")");
}

}  // namespace snvc::api
