#include "snvc/util/image_io.hpp"

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "snvc/error.hpp"

namespace snvc::util {

namespace {

void check_sides(const cv::Mat& m, const std::string& what) {
  if (m.cols > kMaxImageSide || m.rows > kMaxImageSide)
    throw InputError(what, 0, "the image is " + std::to_string(m.cols) + "x" + std::to_string(m.rows) +
                                  " pixels; snvc takes at most " + std::to_string(kMaxImageSide) + " per side");
}

}  // namespace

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
  check_sides(m, path);
  return m;
}

bool png_size(const std::string& path, int& width, int& height) {
  std::ifstream in(path, std::ios::binary);
  unsigned char b[24];
  if (!in.read(reinterpret_cast<char*>(b), 24)) return false;
  static const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (!std::equal(sig, sig + 8, b) || std::string(reinterpret_cast<char*>(b + 12), 4) != "IHDR") return false;
  auto be = [&](int o) {  // big-endian u32; PNG allows up to 2^31 - 1
    return static_cast<int64_t>((uint32_t{b[o]} << 24) | (uint32_t{b[o + 1]} << 16) | (uint32_t{b[o + 2]} << 8) | b[o + 3]);
  };
  const int64_t w = be(16), h = be(20);
  width = static_cast<int>(std::min<int64_t>(w, INT32_MAX)), height = static_cast<int>(std::min<int64_t>(h, INT32_MAX));
  return true;
}

void check_png_pair(const std::string& left, const std::string& right) {
  int size[2][2];
  bool png[2];
  const std::string* path[2] = {&left, &right};
  for (int v = 0; v < 2; ++v) {
    png[v] = png_size(*path[v], size[v][0], size[v][1]);
    if (png[v] && static_cast<int64_t>(size[v][0]) * size[v][1] > kMaxImagePixels)
      throw InputError(*path[v], 0, "the PNG header claims " + std::to_string(size[v][0]) + "x" +
                                        std::to_string(size[v][1]) + " pixels, more than " +
                                        std::to_string(kMaxImagePixels) + " (a broken or hostile file?)");
    if (png[v] && (size[v][0] < 1 || size[v][1] < 1))
      throw InputError(*path[v], 0, "the PNG header claims an empty image");
    if (png[v] && (size[v][0] > kMaxImageSide || size[v][1] > kMaxImageSide))
      throw InputError(*path[v], 0, "the image is " + std::to_string(size[v][0]) + "x" + std::to_string(size[v][1]) +
                                        " pixels; snvc takes at most " + std::to_string(kMaxImageSide) + " per side");
  }
  if (png[0] && png[1] && (size[0][0] != size[1][0] || size[0][1] != size[1][1]))
    throw InputError(right, 0,
                     "left and right images differ in size (" + std::to_string(size[0][0]) + "x" +
                         std::to_string(size[0][1]) + " vs " + std::to_string(size[1][0]) + "x" +
                         std::to_string(size[1][1]) + ")");
}

cv::Mat decode_bgr(const std::vector<uint8_t>& bytes, const std::string& what) {
  cv::Mat m;
  try {
    if (!bytes.empty()) m = cv::imdecode(bytes, cv::IMREAD_COLOR | cv::IMREAD_IGNORE_ORIENTATION);
  } catch (const cv::Exception& e) {
    throw InputError(what, 0, "cannot decode the image: " + e.err);
  }
  if (m.empty()) throw InputError(what, 0, "cannot read the image (not a PNG/JPEG/PPM OpenCV can decode, or truncated)");
  check_sides(m, what);
  return m;
}

cv::Mat read_rgb(const std::string& path) {
  cv::Mat rgb;
  cv::cvtColor(read_bgr(path), rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

}  // namespace snvc::util
