#include "snvc/refine/sample_inputs.hpp"

#include "refine/va_input.hpp"
#include "snvc/error.hpp"
#include "snvc/kitti/label.hpp"

namespace snvc::refine {

SampleInputs sample_inputs(const model::Config& cfg, const std::string& training_dir,
                           const std::vector<std::string>& ids, int n) {
  if (n <= 0) throw Error("sample_inputs: n must be positive, got " + std::to_string(n));
  const size_t crop_n = 3 * static_cast<size_t>(cfg.crop) * cfg.crop;
  const size_t grid_n = 2 * static_cast<size_t>(cfg.grid[0]) * cfg.grid[1] * cfg.grid[2];
  SampleInputs out;
  for (int v = 0; v < 2; ++v) out.crops[v].resize(n * crop_n), out.grids[v].resize(n * grid_n);
  for (const auto& id : ids) {
    if (out.distinct == n) break;
    const auto objects = kitti::read_label_file(training_dir + "/label_2/" + id + ".txt");
    bool used = false;
    cv::Mat rgb_store[2];
    kitti::Calib calib;
    for (const auto& o : objects) {
      if (o.type != "Car" || out.distinct == n) continue;
      if (rgb_store[0].empty()) {
        rgb_store[0] = util::read_rgb(training_dir + "/image_2/" + id + ".png");
        rgb_store[1] = util::read_rgb(training_dir + "/image_3/" + id + ".png");
        calib = kitti::read_calib_file(training_dir + "/calib/" + id + ".txt");
      }
      const cv::Mat* rgb[2] = {&rgb_store[0], &rgb_store[1]};
      const size_t s = static_cast<size_t>(out.distinct);
      float* const c[2] = {out.crops[0].data() + s * crop_n, out.crops[1].data() + s * crop_n};
      float* const g[2] = {out.grids[0].data() + s * grid_n, out.grids[1].data() + s * grid_n};
      geometry::ViewGeometry view[2];
      if (!detail::va_input(geometry::box_of(o), cfg, rgb, calib, view, c, g).empty()) continue;
      ++out.distinct;
      used = true;
    }
    out.frames += used;
  }
  if (out.distinct == 0)
    throw Error(training_dir + ": no Car label of frames " + (ids.empty() ? "(none listed)" : ids.front() + "...") +
                " is seen by both views; cannot build sample inputs");
  for (int i = out.distinct; i < n; ++i)
    for (int v = 0; v < 2; ++v) {
      const size_t src = static_cast<size_t>(i % out.distinct);
      std::copy_n(out.crops[v].begin() + src * crop_n, crop_n, out.crops[v].begin() + i * crop_n);
      std::copy_n(out.grids[v].begin() + src * grid_n, grid_n, out.grids[v].begin() + i * grid_n);
    }
  return out;
}

}  // namespace snvc::refine
