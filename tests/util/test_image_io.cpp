// util::read_bgr: every way an image file can fail is an InputError that names the file.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <iterator>
#include <string>
#include <vector>

#include "common/error_of.hpp"
#include "snvc/util/image_io.hpp"

namespace fs = std::filesystem;

using test::error_of;

namespace {

uint32_t crc32(const std::string& s) {  // the PNG chunk CRC (ISO 3309), bitwise
  uint32_t c = 0xffffffffu;
  for (unsigned char b : s) {
    c ^= b;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
  }
  return c ^ 0xffffffffu;
}

std::string be32(uint32_t v) {
  return {static_cast<char>(v >> 24), static_cast<char>(v >> 16), static_cast<char>(v >> 8), static_cast<char>(v)};
}

std::string chunk(const std::string& type_and_data) {
  return be32(static_cast<uint32_t>(type_and_data.size() - 4)) + type_and_data + be32(crc32(type_and_data));
}

// A PNG signature, a valid IHDR chunk claiming width x height 8-bit RGB pixels, an empty IDAT and IEND.
std::string png_header(uint32_t width, uint32_t height) {
  return std::string("\x89PNG\r\n\x1a\n", 8) +
         chunk("IHDR" + be32(width) + be32(height) + std::string("\x08\x02\x00\x00\x00", 5)) + chunk("IDAT") +
         chunk("IEND");
}

}  // namespace

TEST(ImageIo, ErrorsNameTheFile) {
  const fs::path dir = fs::temp_directory_path() / ("snvc_image_io_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string huge = (dir / "huge.png").string();
  std::ofstream(huge, std::ios::binary) << png_header(100000, 100000);
  // OpenCV itself throws here ("validateInputImageSize ... CV_IO_MAX_IMAGE_PIXELS"), with no file name.
  EXPECT_NE(error_of([&] { snvc::util::read_bgr(huge); }).find(huge + ": cannot decode the image"), std::string::npos)
      << error_of([&] { snvc::util::read_bgr(huge); });
  const std::string junk = (dir / "junk.png").string();
  std::ofstream(junk, std::ios::binary) << "not an image";
  EXPECT_NE(error_of([&] { snvc::util::read_bgr(junk); }).find(junk + ": cannot read the image"), std::string::npos);
  EXPECT_NE(error_of([&] { snvc::util::read_rgb((dir / "none.png").string()); }).find("none.png: no such image file"),
            std::string::npos);
  EXPECT_NE(error_of([&] { snvc::util::read_bgr(dir.string()); }).find("is not an image file"), std::string::npos);
  const std::string ok = (dir / "ok.png").string();
  cv::Mat img(4, 6, CV_8UC3, cv::Scalar(10, 20, 30));  // B, G, R
  ASSERT_TRUE(cv::imwrite(ok, img));
  const cv::Mat rgb = snvc::util::read_rgb(ok);
  ASSERT_EQ(rgb.size(), cv::Size(6, 4));
  EXPECT_EQ(rgb.at<cv::Vec3b>(2, 3), cv::Vec3b(30, 20, 10));
  EXPECT_EQ(snvc::util::read_bgr(ok).at<cv::Vec3b>(0, 0), cv::Vec3b(10, 20, 30));
  fs::remove_all(dir);
}

// The checks before any work: PNG header sizes (no decode), a pair of different sizes, a hostile header; and
// decoding from memory as from a file.
TEST(ImageIo, PngHeadersAreCheckedWithoutDecoding) {
  const fs::path dir = fs::temp_directory_path() / ("snvc_image_png_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string a = (dir / "a.png").string(), b = (dir / "b.png").string(), huge = (dir / "huge.png").string();
  ASSERT_TRUE(cv::imwrite(a, cv::Mat(4, 6, CV_8UC3, cv::Scalar(1, 2, 3))));
  ASSERT_TRUE(cv::imwrite(b, cv::Mat(5, 6, CV_8UC3, cv::Scalar(1, 2, 3))));
  std::ofstream(huge, std::ios::binary) << png_header(100000, 100000);
  int w = 0, h = 0;
  ASSERT_TRUE(snvc::util::png_size(a, w, h));
  EXPECT_EQ(w, 6);
  EXPECT_EQ(h, 4);
  ASSERT_TRUE(snvc::util::png_size(huge, w, h));
  EXPECT_EQ(w, 100000);
  EXPECT_NO_THROW(snvc::util::check_png_pair(a, a));
  EXPECT_NE(error_of([&] { snvc::util::check_png_pair(a, b); }).find(b + ": left and right images differ in size (6x4 vs 6x5)"),
            std::string::npos);
  EXPECT_NE(error_of([&] { snvc::util::check_png_pair(huge, huge); }).find(huge + ": the PNG header claims 100000x100000"),
            std::string::npos);
  const std::string text = (dir / "t.png").string();
  std::ofstream(text) << "not a png";
  EXPECT_FALSE(snvc::util::png_size(text, w, h));
  EXPECT_NO_THROW(snvc::util::check_png_pair(text, a));  // not a PNG: left to the decoder
  std::ifstream in(a, std::ios::binary);
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const cv::Mat m = snvc::util::decode_bgr(bytes, "mem.png");
  EXPECT_EQ(m.at<cv::Vec3b>(1, 1), cv::Vec3b(1, 2, 3));
  EXPECT_NE(error_of([] { snvc::util::decode_bgr({1, 2, 3}, "mem.png"); }).find("mem.png: cannot read the image"),
            std::string::npos);
  EXPECT_NE(error_of([] { snvc::util::decode_bgr({}, "empty.png"); }).find("empty.png: cannot read"), std::string::npos);
  fs::remove_all(dir);
}

// Regression (tools/fuzz image_crop): a JPEG of 1242x44407 pixels reached V-A's crop, where OpenCV's warpAffine
// asserts sides below SHRT_MAX inside a parallel region and the process terminated. Such images are refused when
// decoded or, for PNG, from the header.
TEST(ImageIo, ImagesWithASideOver32766PixelsAreRefused) {
  const fs::path dir = fs::temp_directory_path() / ("snvc_image_tall_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string tall = (dir / "tall.png").string();
  ASSERT_TRUE(cv::imwrite(tall, cv::Mat(40000, 1, CV_8UC3, cv::Scalar(1, 2, 3))));
  EXPECT_NE(error_of([&] { snvc::util::read_bgr(tall); }).find(tall + ": the image is 1x40000 pixels; snvc takes at most 32766"),
            std::string::npos)
      << error_of([&] { snvc::util::read_bgr(tall); });
  EXPECT_NE(error_of([&] { snvc::util::check_png_pair(tall, tall); }).find("1x40000 pixels"), std::string::npos);
  const std::string edge = (dir / "edge.png").string();
  ASSERT_TRUE(cv::imwrite(edge, cv::Mat(32766, 1, CV_8UC3, cv::Scalar(1, 2, 3))));
  EXPECT_EQ(snvc::util::read_bgr(edge).rows, 32766);
  fs::remove_all(dir);
}
