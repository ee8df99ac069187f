#include "snvc/refine/box_refiner.hpp"

#include <chrono>

#include "snvc/error.hpp"
#include "snvc/model/main_net.hpp"
#include "snvc/model/vernier_net.hpp"
#include "refine/va_input.hpp"

namespace snvc::refine {

BoxRefiner::BoxRefiner(vk::Context& ctx, const model::SafeTensors& weights, int batch, const model::MainNet* m)
    : ctx_(ctx), batch_(batch) {
  const auto meta = weights.metadata().find("snvc_config");
  if (meta == weights.metadata().end())
    throw Error(weights.path() + ": not an snvc weight file (no \"snvc_config\" in the safetensors metadata)");
  cfg_ = model::Config::from_json(meta->second, weights.path());
  if (cfg_.num_parts != 9)
    throw Error(weights.path() + ": the refinement registers 9 parts; this model predicts " +
                std::to_string(cfg_.num_parts));
  if (batch_ < 1) throw Error("BoxRefiner: batch must be >= 1");
  model::NetOptions opt;
  if (cfg_.sampled()) {
    if (!m) throw Error(weights.path() + ": V-S weights refine from M's geometric volume (the cascade, --refine vs)");
    const model::MainConfig& mc = m->config();
    gv_range_ = {mc.grid_x, mc.grid_y, mc.grid_z};
    opt.gv = &m->tensor("gv");
    if (opt.gv->shape()[1] != cfg_.voxel_channels())
      throw Error(weights.path() + ": V-S takes a " + std::to_string(cfg_.voxel_channels()) +
                  "-channel geometric volume, this M's has " + std::to_string(opt.gv->shape()[1]) + " channels");
  }
  net_ = std::make_unique<model::VernierNet>(ctx, cfg_, weights, batch_, opt);
}

BoxRefiner::~BoxRefiner() = default;

std::vector<BoxRefiner::Result> BoxRefiner::refine(const cv::Mat& left_rgb, const cv::Mat& right_rgb,
                                                   const kitti::Calib& calib,
                                                   const std::vector<geometry::Box3d>& boxes, PartsMode mode) {
  std::vector<Result> out(boxes.size());
  const int S = cfg_.crop;
  const size_t crop_n = 3 * static_cast<size_t>(S) * S, grid_n = 2 * static_cast<size_t>(net_->points());
  const size_t map_n = 9 * static_cast<size_t>(cfg_.grid[1]) * cfg_.grid[2];
  std::vector<float> crops[2] = {std::vector<float>(batch_ * crop_n, 0.0f), std::vector<float>(batch_ * crop_n, 0.0f)};
  std::vector<float> grids[2] = {std::vector<float>(batch_ * grid_n, 0.0f), std::vector<float>(batch_ * grid_n, 0.0f)};
  const bool vs = cfg_.sampled();
  const size_t gv_n = 3 * static_cast<size_t>(net_->points());
  std::vector<float> gv_grids(vs ? batch_ * gv_n : 0, 0.0f);
  const cv::Mat* rgb[2] = {&left_rgb, &right_rgb};
  std::vector<size_t> slots;
  auto flush = [&] {
    if (slots.empty()) return;
    const auto t0 = std::chrono::steady_clock::now();
    if (vs)
      net_->run_sampled(gv_grids);
    else
      net_->run(crops[0], crops[1], grids[0], grids[1]);
    const auto ncf = net_->read("ncf"), coords = net_->read("coordinates");
    network_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    for (size_t s = 0; s < slots.size(); ++s) {
      const auto r = refine_box(boxes[slots[s]], cfg_, ncf.data() + s * map_n, coords.data() + s * 18, mode);
      Result& res = out[slots[s]];
      res.kind = r.kept ? Result::Kind::kRefined : Result::Kind::kFiltered;
      res.x = r.x, res.z = r.z, res.ry = mode == PartsMode::kAll ? r.ry : boxes[slots[s]].ry;
    }
    slots.clear();
  };
  for (size_t i = 0; i < boxes.size(); ++i) {
    const auto& b = boxes[i];
    out[i].x = b.x, out[i].z = b.z, out[i].ry = b.ry;
    if (vs) {
      // GV is zero outside M's range: a box whose centre lies there has nothing to refine from.
      const auto inside = [](double v, const std::array<double, 2>& r) { return v > r[0] && v < r[1]; };
      const double yc = b.y - b.h / 2;
      if (!inside(b.x, gv_range_.x) || !inside(yc, gv_range_.y) || !inside(b.z, gv_range_.z)) {
        out[i].why = "centre outside M's volume";
        continue;
      }
      const size_t s = slots.size();
      geometry::gv_grid(b, cfg_, gv_range_, gv_grids.data() + s * gv_n);
      slots.push_back(i);
      if (static_cast<int>(slots.size()) == batch_) flush();
      continue;
    }
    geometry::ViewGeometry view[2];
    const size_t s = slots.size();
    float* const c[2] = {crops[0].data() + s * crop_n, crops[1].data() + s * crop_n};
    float* const gr[2] = {grids[0].data() + s * grid_n, grids[1].data() + s * grid_n};
    out[i].why = detail::va_input(b, cfg_, rgb, calib, view, c, gr);
    if (!out[i].why.empty()) continue;
    slots.push_back(i);
    if (static_cast<int>(slots.size()) == batch_) flush();
  }
  flush();
  return out;
}

}  // namespace snvc::refine
