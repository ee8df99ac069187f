#include "snvc/util/image_io.hpp"

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "snvc/error.hpp"

namespace snvc::util {

namespace {

uint32_t be32(const uint8_t* p) { return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | p[3]; }
uint32_t be16(const uint8_t* p) { return (uint32_t{p[0]} << 8) | p[1]; }

// PNG: the signature, then IHDR first (the format requires it), width and height big-endian u32.
void png_header(const uint8_t* d, size_t n, ImageHeader& h) {
  h.format = ImageHeader::Format::kPng;
  if (n < 24) return;
  if (std::string(reinterpret_cast<const char*>(d + 12), 4) != "IHDR") {
    h.width = h.height = 0;
    return;
  }
  h.width = be32(d + 16), h.height = be32(d + 20);
}

// JPEG: marker segments from SOI to the first frame header (SOF0-SOF15 except DHT C4, JPG C8, DAC CC), which holds
// the height and width (big-endian u16, offsets 3 and 5 of its payload), as libjpeg reads them.
void jpeg_header(const uint8_t* d, size_t n, ImageHeader& h) {
  h.format = ImageHeader::Format::kJpeg;
  size_t p = 2;
  while (true) {
    if (p >= n) return;
    if (d[p] != 0xFF) {  // libjpeg skips garbage before a marker; so do we
      ++p;
      continue;
    }
    while (p < n && d[p] == 0xFF) ++p;  // fill bytes
    if (p >= n) return;
    const uint8_t m = d[p++];
    if (m == 0x00 || m == 0x01 || m == 0xD8 || (m >= 0xD0 && m <= 0xD7)) continue;  // no length field
    if (m == 0xD9 || m == 0xDA) {  // EOI or scan data before any frame header
      h.width = h.height = 0;
      return;
    }
    if (p + 2 > n) return;
    const size_t len = be16(d + p);
    if (m >= 0xC0 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC) {
      if (p + 7 > n) return;
      h.height = be16(d + p + 3), h.width = be16(d + p + 5);
      return;
    }
    if (len < 2) {
      h.width = h.height = 0;
      return;
    }
    p += len;
  }
}

// PNM (P1-P6): 'P', the digit, whitespace, then width and height in decimal, with '#' comments to the end of a line
// allowed between them (OpenCV's PxM reader).
void pnm_header(const uint8_t* d, size_t n, ImageHeader& h) {
  h.format = ImageHeader::Format::kPnm;
  size_t p = 2;
  int64_t v[2];
  for (int k = 0; k < 2; ++k) {
    while (true) {
      while (p < n && std::isspace(d[p])) ++p;
      if (p < n && d[p] == '#') {
        while (p < n && d[p] != '\n' && d[p] != '\r') ++p;
        continue;
      }
      break;
    }
    if (p >= n) return;
    if (!std::isdigit(d[p])) {
      h.width = h.height = 0;
      return;
    }
    v[k] = 0;
    while (p < n && std::isdigit(d[p])) {
      v[k] = std::min<int64_t>(v[k] * 10 + (d[p] - '0'), INT64_C(1) << 40);  // saturated: only "too big" matters
      ++p;
    }
    if (p >= n) return;  // the number may go on
  }
  h.width = v[0], h.height = v[1];
}

const char* format_name(ImageHeader::Format f) {
  switch (f) {
    case ImageHeader::Format::kPng: return "PNG";
    case ImageHeader::Format::kJpeg: return "JPEG";
    case ImageHeader::Format::kPnm: return "PNM";
    case ImageHeader::Format::kUnknown: break;
  }
  return "unknown";
}

void check_sides(int64_t w, int64_t h, const std::string& what) {
  if (w > kMaxImageSide || h > kMaxImageSide)
    throw InputError(what, 0, "the image is " + std::to_string(w) + "x" + std::to_string(h) +
                                  " pixels; snvc takes at most " + std::to_string(kMaxImageSide) + " per side");
}

// The whole file (whole = true: refused over kMaxImageFileBytes) or its first `prefix` bytes.
std::vector<uint8_t> read_file(const std::string& path, bool whole, int64_t prefix = 0) {
  std::error_code ec;
  const auto st = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(st)) throw InputError(path, 0, "no such image file");
  if (!std::filesystem::is_regular_file(st)) throw InputError(path, 0, "is not an image file (a folder?)");
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) throw InputError(path, 0, "cannot read the image file: " + ec.message());
  if (whole && static_cast<int64_t>(size) > kMaxImageFileBytes)
    throw InputError(path, 0, "the image file has " + std::to_string(size) + " bytes, more than " +
                                  std::to_string(kMaxImageFileBytes) + " (the largest snvc reads)");
  std::vector<uint8_t> bytes(static_cast<size_t>(whole ? static_cast<int64_t>(size) : std::min<int64_t>(static_cast<int64_t>(size), prefix)));
  std::ifstream in(path, std::ios::binary);
  if (!in || !in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(bytes.size())))
    throw InputError(path, 0, "cannot read the image file");
  return bytes;
}

}  // namespace

ImageHeader read_image_header(const uint8_t* d, size_t n) {
  ImageHeader h;
  static const uint8_t png_sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (n >= 8 && std::equal(png_sig, png_sig + 8, d))
    png_header(d, n, h);
  else if (n >= 3 && d[0] == 0xFF && d[1] == 0xD8 && d[2] == 0xFF)  // SOI and the next marker: OpenCV's signature
    jpeg_header(d, n, h);
  else if (n >= 3 && d[0] == 'P' && d[1] >= '1' && d[1] <= '6' && std::isspace(d[2]))
    pnm_header(d, n, h);
  return h;
}

void check_image_header(const ImageHeader& h, const std::string& what) {
  if (h.format == ImageHeader::Format::kUnknown)
    throw InputError(what, 0, "not a PNG, JPEG or PNM (P1-P6) image: snvc decodes only these");
  if (h.width < 0) return;
  const std::string fmt = format_name(h.format);
  if (h.width == 0 || h.height == 0)
    throw InputError(what, 0, "the " + fmt + " header gives no image size (" + std::to_string(h.width) + "x" +
                                  std::to_string(h.height) + "): a broken file?");
  // Each side first: PNG's are u32, so the product alone could overflow.
  if (h.width > kMaxImagePixels || h.height > kMaxImagePixels || h.width * h.height > kMaxImagePixels)
    throw InputError(what, 0, "the " + fmt + " header claims " + std::to_string(h.width) + "x" +
                                  std::to_string(h.height) + " pixels, more than " + std::to_string(kMaxImagePixels) +
                                  " (a broken or hostile file?)");
  check_sides(h.width, h.height, what);
}

cv::Mat decode_bgr(const std::vector<uint8_t>& bytes, const std::string& what) {
  const ImageHeader h = read_image_header(bytes.data(), bytes.size());
  check_image_header(h, what);
  if (h.width < 0) throw InputError(what, 0, "the file ends before its image size (truncated?)");
  cv::Mat m;
  try {
    m = cv::imdecode(bytes, cv::IMREAD_COLOR | cv::IMREAD_IGNORE_ORIENTATION);
  } catch (const cv::Exception& e) {
    throw InputError(what, 0, "cannot decode the image: " + e.err);
  }
  if (m.empty()) throw InputError(what, 0, "cannot decode the " + std::string(format_name(h.format)) + " image (broken or truncated)");
  check_sides(m.cols, m.rows, what);
  return m;
}

cv::Mat read_bgr(const std::string& path) { return decode_bgr(read_file(path, true), path); }

cv::Mat read_rgb(const std::string& path) {
  cv::Mat rgb;
  cv::cvtColor(read_bgr(path), rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

void check_image_pair(const std::string& left, const std::string& right) {
  ImageHeader h[2];
  const std::string* path[2] = {&left, &right};
  for (int v = 0; v < 2; ++v) {
    const std::vector<uint8_t> head = read_file(*path[v], false, int64_t{256} << 10);
    h[v] = read_image_header(head.data(), head.size());
    check_image_header(h[v], *path[v]);
  }
  if (h[0].width > 0 && h[1].width > 0 && (h[0].width != h[1].width || h[0].height != h[1].height))
    throw InputError(right, 0,
                     "left and right images differ in size (" + std::to_string(h[0].width) + "x" +
                         std::to_string(h[0].height) + " vs " + std::to_string(h[1].width) + "x" +
                         std::to_string(h[1].height) + ")");
}

}  // namespace snvc::util
