// Reading image files: every failure is an InputError naming the file (OpenCV's own exceptions, e.g. for a PNG whose
// header claims 100000 x 100000 pixels, carry no file name). Only PNG, JPEG and PNM (P1-P6) files are decoded, and
// only after their header's size has been checked: a 215-byte JPEG may claim 12919 x 55812 pixels, and OpenCV
// allocates what a header claims before it reads a pixel.
#pragma once
#include <opencv2/core.hpp>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace snvc::util {

// The most pixels an image may have (checked from its header, before decoding).
constexpr int64_t kMaxImagePixels = int64_t{1} << 26;  // 67 Mpixel; KITTI's are 0.47
// The longest side snvc takes (OpenCV's warpAffine, V-A's crop, needs sides below SHRT_MAX); every header and every
// decoded image is checked against it.
constexpr int kMaxImageSide = 32766;
// The largest image file read (a PNG at the pixel limit, uncompressed, is ~200 MB).
constexpr int64_t kMaxImageFileBytes = int64_t{1} << 30;

// What an image file's first bytes say, read without decoding.
struct ImageHeader {
  enum class Format { kUnknown, kPng, kJpeg, kPnm };
  Format format = Format::kUnknown;
  // -1: the size lies beyond the bytes given (a JPEG's frame header after long metadata); 0 x 0: the file has none.
  int64_t width = -1, height = -1;
};
ImageHeader read_image_header(const uint8_t* data, size_t size);
// InputError naming `what` unless the header is of a format snvc decodes and, where its size is known, the size is
// within kMaxImagePixels and kMaxImageSide.
void check_image_header(const ImageHeader& h, const std::string& what);

// An image file as 8-bit BGR (cv::imread's colour order), EXIF orientation ignored, after check_image_header.
cv::Mat read_bgr(const std::string& path);
// The same as 8-bit RGB.
cv::Mat read_rgb(const std::string& path);
// An image file's bytes decoded as read_bgr decodes a file; `what` names it in errors.
cv::Mat decode_bgr(const std::vector<uint8_t>& bytes, const std::string& what);

// The cheap checks of a stereo pair before any work, from the files' first 256 KiB: both are images of a format
// snvc decodes, their sizes are within the limits and, where both are known, equal. InputError naming the file.
void check_image_pair(const std::string& left, const std::string& right);

}  // namespace snvc::util
