// Reading image files: every failure is an InputError naming the file (OpenCV's own exceptions, e.g. for a PNG whose
// header claims 100000 x 100000 pixels, carry no file name).
#pragma once
#include <opencv2/core.hpp>
#include <cstdint>
#include <string>
#include <vector>

namespace snvc::util {

// An image file as 8-bit BGR (cv::imread's colour order), EXIF orientation ignored; InputError for an image with a
// side over kMaxImageSide.
cv::Mat read_bgr(const std::string& path);
// The same as 8-bit RGB.
cv::Mat read_rgb(const std::string& path);
// Width and height from a PNG file's header (IHDR), without decoding; false when the file is not a PNG.
bool png_size(const std::string& path, int& width, int& height);
// The cheap checks of a stereo pair before any work: where both files are PNGs, their header sizes are equal and at
// most kMaxImagePixels; InputError naming the file otherwise. (Other formats are checked when decoded.)
constexpr int64_t kMaxImagePixels = int64_t{1} << 26;  // 67 Mpixel; KITTI's are 0.47
// The longest side snvc takes (OpenCV's warpAffine, V-A's crop, needs sides below SHRT_MAX); every decoded image and
// every PNG header is checked against it.
constexpr int kMaxImageSide = 32766;
void check_png_pair(const std::string& left, const std::string& right);
// An image file's bytes decoded as read_bgr decodes a file; `what` names it in errors.
cv::Mat decode_bgr(const std::vector<uint8_t>& bytes, const std::string& what);

}  // namespace snvc::util
