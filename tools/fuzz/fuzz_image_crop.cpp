// Fuzz target: an image file's bytes through what snvc refine does with a proposal's images: decode (OpenCV, as
// util::read_bgr), then V-A's input for a box — both views' geometry and checks, the crops (warpAffine), their
// normalisation and the grids (refine/va_input.hpp) — with the tiny preset and the bundled sample's calibration.
// Input: 28 bytes = the box (h, w, l, x, y, z, ry as float32, kept only when finite, as the label parser keeps
// them; any magnitude), then the image file.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "refine/va_input.hpp"
#include "snvc/error.hpp"
#include "snvc/geometry/roi.hpp"
#include "snvc/kitti/calib.hpp"
#include "snvc/model/config.hpp"
#include "snvc/util/image_io.hpp"

namespace {

// The bundled sample's frame 000000 (tests/data/sample/training/calib/000000.txt), P2 and P3.
snvc::kitti::Calib sample_calib() {
  snvc::kitti::Calib c;
  c.P[2] << 721.5377, 0, 609.5593, 44.85728, 0, 721.5377, 172.854, 0.2163791, 0, 0, 1, 0.002745884;
  c.P[3] << 721.5377, 0, 609.5593, -339.5242, 0, 721.5377, 172.854, 2.199936, 0, 0, 1, 0.002729905;
  c.P[0] = c.P[1] = c.P[2];
  return c;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 28) return 0;
  float f[7];
  std::memcpy(f, data, sizeof f);
  for (float v : f)
    if (!std::isfinite(v)) return 0;
  if (!(f[0] > 0 && f[1] > 0 && f[2] > 0)) return 0;  // refine's check of a selected line
  static const snvc::model::Config cfg = snvc::model::Config::preset_named("tiny");
  static const snvc::kitti::Calib calib = sample_calib();
  try {
    const cv::Mat bgr = snvc::util::decode_bgr(std::vector<uint8_t>(data + 28, data + size), "fuzz.png");
    cv::Mat rgb;
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    const cv::Mat* views[2] = {&rgb, &rgb};
    const snvc::geometry::Box3d box{f[0], f[1], f[2], f[3], f[4], f[5], f[6]};
    const size_t S = static_cast<size_t>(cfg.crop);
    const size_t P = static_cast<size_t>(cfg.grid[0]) * cfg.grid[1] * cfg.grid[2];
    std::vector<float> crops[2] = {std::vector<float>(3 * S * S), std::vector<float>(3 * S * S)};
    std::vector<float> grids[2] = {std::vector<float>(2 * P), std::vector<float>(2 * P)};
    float* const c[2] = {crops[0].data(), crops[1].data()};
    float* const g[2] = {grids[0].data(), grids[1].data()};
    snvc::geometry::ViewGeometry view[2];
    (void)snvc::refine::detail::va_input(box, cfg, views, calib, view, c, g);
  } catch (const snvc::Error&) {
  }
  return 0;
}
