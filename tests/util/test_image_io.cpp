// util::read_bgr and the header checks: every way an image file can fail is an InputError that names the file.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <iterator>
#include <string>
#include <utility>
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
  // Refused from the header: OpenCV itself would throw ("validateInputImageSize ... CV_IO_MAX_IMAGE_PIXELS") with
  // no file name.
  EXPECT_NE(error_of([&] { snvc::util::read_bgr(huge); }).find(huge + ": the PNG header claims 100000x100000"),
            std::string::npos)
      << error_of([&] { snvc::util::read_bgr(huge); });
  const std::string junk = (dir / "junk.png").string();
  std::ofstream(junk, std::ios::binary) << "not an image";
  EXPECT_NE(error_of([&] { snvc::util::read_bgr(junk); }).find(junk + ": not a PNG, JPEG or PNM"), std::string::npos);
  const std::string empty = (dir / "empty.png").string();
  std::ofstream(empty, std::ios::binary).flush();
  EXPECT_NE(error_of([&] { snvc::util::read_bgr(empty); }).find(empty + ": not a PNG"), std::string::npos);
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
  // A PNG cut after its header: the size is fine, the decoder fails, the error names the file.
  std::ifstream in(ok, std::ios::binary);
  const std::string whole((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string cut = (dir / "cut.png").string();
  std::ofstream(cut, std::ios::binary) << whole.substr(0, 40);
  EXPECT_NE(error_of([&] { snvc::util::read_bgr(cut); }).find(cut + ": cannot decode the PNG image"), std::string::npos)
      << error_of([&] { snvc::util::read_bgr(cut); });
  fs::remove_all(dir);
}

namespace {

std::vector<uint8_t> encoded(const std::string& ext, const cv::Mat& m) {
  std::vector<uint8_t> b;
  EXPECT_TRUE(cv::imencode(ext, m, b)) << ext;
  return b;
}

snvc::util::ImageHeader header_of(const std::vector<uint8_t>& b) { return snvc::util::read_image_header(b.data(), b.size()); }

}  // namespace

// The header reader against what OpenCV's own encoders write, for every format snvc decodes; other formats refused.
TEST(ImageIo, HeadersGiveTheSizeOfEveryFormatSnvcDecodes) {
  using F = snvc::util::ImageHeader::Format;
  const cv::Mat m(37, 53, CV_8UC3, cv::Scalar(1, 2, 3));
  for (const auto& [ext, fmt] : {std::pair<std::string, F>{".png", F::kPng}, {".jpg", F::kJpeg}, {".ppm", F::kPnm}, {".pgm", F::kPnm}}) {
    const cv::Mat src = ext == ".pgm" ? cv::Mat(37, 53, CV_8UC1, cv::Scalar(9)) : m;
    const std::vector<uint8_t> b = encoded(ext, src);
    const snvc::util::ImageHeader h = header_of(b);
    EXPECT_EQ(h.format, fmt) << ext;
    EXPECT_EQ(h.width, 53) << ext;
    EXPECT_EQ(h.height, 37) << ext;
    EXPECT_EQ(snvc::util::decode_bgr(b, "m" + ext).size(), cv::Size(53, 37)) << ext;
    // Cut before the size: not known yet, so a pair check lets it pass and the decoder refuses it.
    const std::vector<uint8_t> head(b.begin(), b.begin() + (fmt == F::kPnm ? 6 : 10));  // "P6\n53 ": width only
    EXPECT_EQ(header_of(head).width, -1) << ext;
    EXPECT_NE(error_of([&] { snvc::util::decode_bgr(head, "cut" + ext); }).find("cut" + ext + ": the file ends before"),
              std::string::npos) << ext;
  }
  // Regression (tools/fuzz image_crop, UBSan): PNG sizes are u32; their product overflowed int64 in the check.
  const std::string big = png_header(3739761652u, 2984919920u);
  EXPECT_NE(error_of([&] { snvc::util::decode_bgr(std::vector<uint8_t>(big.begin(), big.end()), "big.png"); })
                .find("big.png: the PNG header claims 3739761652x2984919920 pixels"),
            std::string::npos);
  // A PNM with comments between its numbers.
  const std::string pnm = "P6\n# made by hand\n4 # width\n3\n255\n" + std::string(4 * 3 * 3, '\x7f');
  const snvc::util::ImageHeader h = header_of(std::vector<uint8_t>(pnm.begin(), pnm.end()));
  EXPECT_EQ(h.width, 4);
  EXPECT_EQ(h.height, 3);
  EXPECT_EQ(snvc::util::decode_bgr(std::vector<uint8_t>(pnm.begin(), pnm.end()), "c.ppm").at<cv::Vec3b>(2, 3),
            cv::Vec3b(127, 127, 127));
  // BMP decodes in OpenCV, but snvc refuses it: its header is not checked before the decoder allocates.
  EXPECT_NE(error_of([&] { snvc::util::decode_bgr(encoded(".bmp", m), "m.bmp"); }).find("m.bmp: not a PNG, JPEG or PNM"),
            std::string::npos);
}

// Regression (tools/fuzz image_crop, out of memory): a 215-byte JPEG whose frame header claims 12919x55812 pixels
// made cv::imdecode allocate 2.16 GB before reading a pixel. Refused from the header now, as is any claim beyond
// kMaxImagePixels; a JPEG header within the limits still decodes.
TEST(ImageIo, AJpegClaimingMorePixelsThanTheLimitIsRefusedBeforeDecoding) {
  std::vector<uint8_t> b = encoded(".jpg", cv::Mat(8, 8, CV_8UC3, cv::Scalar(40, 50, 60)));
  size_t sof = 0;
  for (size_t i = 2; i + 9 < b.size(); ++i)
    if (b[i] == 0xFF && b[i + 1] == 0xC0) {
      sof = i;
      break;
    }
  ASSERT_GT(sof, 0u);
  auto claim = [&](int w, int h) {  // height and width at offsets 5 and 7 from the marker, big-endian
    b[sof + 5] = static_cast<uint8_t>(h >> 8), b[sof + 6] = static_cast<uint8_t>(h);
    b[sof + 7] = static_cast<uint8_t>(w >> 8), b[sof + 8] = static_cast<uint8_t>(w);
  };
  claim(12919, 55812);
  EXPECT_EQ(header_of(b).width, 12919);
  EXPECT_NE(error_of([&] { snvc::util::decode_bgr(b, "bomb.jpg"); })
                .find("bomb.jpg: the JPEG header claims 12919x55812 pixels, more than 67108864"),
            std::string::npos)
      << error_of([&] { snvc::util::decode_bgr(b, "bomb.jpg"); });
  claim(12919, 0);  // height 0 (a DNL marker's job, which libjpeg does not support)
  EXPECT_NE(error_of([&] { snvc::util::decode_bgr(b, "dnl.jpg"); }).find("dnl.jpg: the JPEG header gives no image size"),
            std::string::npos);
  claim(8, 8);
  EXPECT_EQ(snvc::util::decode_bgr(b, "ok.jpg").size(), cv::Size(8, 8));
}

// The checks of a stereo pair before any work, from the headers (no decode): sizes that differ, a hostile header,
// a file that is not an image.
TEST(ImageIo, PairsAreCheckedFromTheirHeaders) {
  const fs::path dir = fs::temp_directory_path() / ("snvc_image_png_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string a = (dir / "a.png").string(), b = (dir / "b.png").string(), huge = (dir / "huge.png").string();
  ASSERT_TRUE(cv::imwrite(a, cv::Mat(4, 6, CV_8UC3, cv::Scalar(1, 2, 3))));
  ASSERT_TRUE(cv::imwrite(b, cv::Mat(5, 6, CV_8UC3, cv::Scalar(1, 2, 3))));
  const std::string j = (dir / "j.png").string();  // a JPEG under a .png name is decoded as what it is
  ASSERT_TRUE(cv::imwrite((dir / "j.jpg").string(), cv::Mat(4, 6, CV_8UC3, cv::Scalar(1, 2, 3))));
  fs::rename(dir / "j.jpg", j);
  std::ofstream(huge, std::ios::binary) << png_header(100000, 100000);
  EXPECT_NO_THROW(snvc::util::check_image_pair(a, a));
  EXPECT_NO_THROW(snvc::util::check_image_pair(a, j));
  EXPECT_NE(error_of([&] { snvc::util::check_image_pair(a, b); }).find(b + ": left and right images differ in size (6x4 vs 6x5)"),
            std::string::npos);
  EXPECT_NE(error_of([&] { snvc::util::check_image_pair(huge, huge); }).find(huge + ": the PNG header claims 100000x100000"),
            std::string::npos);
  const std::string text = (dir / "t.png").string();
  std::ofstream(text) << "not a png";
  EXPECT_NE(error_of([&] { snvc::util::check_image_pair(a, text); }).find(text + ": not a PNG, JPEG or PNM"),
            std::string::npos);
  EXPECT_NE(error_of([&] { snvc::util::check_image_pair((dir / "no.png").string(), a); }).find("no.png: no such image file"),
            std::string::npos);
  fs::remove_all(dir);
}

// Regression (tools/fuzz image_crop): a JPEG of 1242x44407 pixels reached V-A's crop, where OpenCV's warpAffine
// asserts sides below SHRT_MAX inside a parallel region and the process terminated. Such images are refused from
// their header.
TEST(ImageIo, ImagesWithASideOver32766PixelsAreRefused) {
  const fs::path dir = fs::temp_directory_path() / ("snvc_image_tall_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string tall = (dir / "tall.png").string();
  ASSERT_TRUE(cv::imwrite(tall, cv::Mat(40000, 1, CV_8UC3, cv::Scalar(1, 2, 3))));
  EXPECT_NE(error_of([&] { snvc::util::read_bgr(tall); }).find(tall + ": the image is 1x40000 pixels; snvc takes at most 32766"),
            std::string::npos)
      << error_of([&] { snvc::util::read_bgr(tall); });
  EXPECT_NE(error_of([&] { snvc::util::check_image_pair(tall, tall); }).find("1x40000 pixels"), std::string::npos);
  const std::string edge = (dir / "edge.png").string();
  ASSERT_TRUE(cv::imwrite(edge, cv::Mat(32766, 1, CV_8UC3, cv::Scalar(1, 2, 3))));
  EXPECT_EQ(snvc::util::read_bgr(edge).rows, 32766);
  fs::remove_all(dir);
}
