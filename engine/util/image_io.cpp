#include "snvc/util/image_io.hpp"

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "snvc/error.hpp"

namespace snvc::util {

cv::Mat read_bgr(const std::string& path) {
  std::error_code ec;
  const auto st = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(st)) throw InputError(path, 0, "no such image file");
  if (!std::filesystem::is_regular_file(st)) throw InputError(path, 0, "is not an image file (a folder?)");
  cv::Mat m;
  try {
    m = cv::imread(path, cv::IMREAD_COLOR | cv::IMREAD_IGNORE_ORIENTATION);
  } catch (const cv::Exception& e) {
    // OpenCV refuses images beyond 2^30 pixels (CV_IO_MAX_IMAGE_PIXELS) this way, among others.
    throw InputError(path, 0, "cannot decode the image: " + e.err);
  }
  if (m.empty()) throw InputError(path, 0, "cannot read the image (not a PNG/JPEG/PPM OpenCV can decode, or truncated)");
  return m;
}

cv::Mat decode_bgr(const std::vector<uint8_t>& bytes, const std::string& what) {
  cv::Mat m;
  try {
    if (!bytes.empty()) m = cv::imdecode(bytes, cv::IMREAD_COLOR | cv::IMREAD_IGNORE_ORIENTATION);
  } catch (const cv::Exception& e) {
    throw InputError(what, 0, "cannot decode the image: " + e.err);
  }
  if (m.empty()) throw InputError(what, 0, "cannot read the image (not a PNG/JPEG/PPM OpenCV can decode, or truncated)");
  return m;
}

cv::Mat read_rgb(const std::string& path) {
  cv::Mat rgb;
  cv::cvtColor(read_bgr(path), rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

}  // namespace snvc::util
