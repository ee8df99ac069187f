// Reading image files: every failure is an InputError naming the file (OpenCV's own exceptions, e.g. for a PNG whose
// header claims 100000 x 100000 pixels, carry no file name).
#pragma once
#include <opencv2/core.hpp>
#include <cstdint>
#include <string>
#include <vector>

namespace snvc::util {

// An image file as 8-bit BGR (cv::imread's colour order), EXIF orientation ignored.
cv::Mat read_bgr(const std::string& path);
// The same as 8-bit RGB.
cv::Mat read_rgb(const std::string& path);
// An image file's bytes decoded as read_bgr decodes a file; `what` names it in errors.
cv::Mat decode_bgr(const std::vector<uint8_t>& bytes, const std::string& what);

}  // namespace snvc::util
