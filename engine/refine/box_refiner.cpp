#include "snvc/refine/box_refiner.hpp"

#include <chrono>

#include "refine/va_input.hpp"
#include "snvc/error.hpp"
#include "snvc/model/main_net.hpp"
#include "snvc/model/vernier_net.hpp"

namespace snvc::refine {

struct BoxRefiner::Slot {
  geometry::Box3d box;
  geometry::ViewGeometry view[2];
  cv::Mat crop[2];
  Done done;
};

BoxRefiner::BoxRefiner(vk::Context& ctx, const model::WeightFile& weights, int batch, const model::MainNet* m,
                       PartsMode mode)
    : ctx_(ctx), batch_(batch), mode_(mode) {
  model::require_vernier(weights, "refine::BoxRefiner");
  cfg_ = weights.vernier;
  if (batch_ < 1) throw Error("the refinement batch must be at least 1 proposal, got " + std::to_string(batch_));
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
  try {
    net_ = std::make_unique<model::VernierNet>(ctx, cfg_, weights.tensors, batch_, opt);
  } catch (const Error& e) {
    throw Error(std::string(e.what()) + " (weights " + weights.path() + " do not fit their config)");
  }
  const size_t S = static_cast<size_t>(cfg_.crop), B = static_cast<size_t>(batch_);
  map_n_ = 9 * static_cast<size_t>(cfg_.grid[1]) * cfg_.grid[2];
  if (cfg_.sampled()) {
    gv_n_ = 3 * static_cast<size_t>(net_->points());
    gv_grids_.assign(B * gv_n_, 0.0f);
  } else {
    crop_n_ = 3 * S * S, grid_n_ = 2 * static_cast<size_t>(net_->points());
    for (int v = 0; v < 2; ++v) crops_[v].assign(B * crop_n_, 0.0f), grids_[v].assign(B * grid_n_, 0.0f);
  }
}

BoxRefiner::~BoxRefiner() = default;

size_t BoxRefiner::queued() const { return slots_.size(); }

std::string BoxRefiner::submit(const cv::Mat* const rgb[2], const kitti::Calib& calib, const geometry::Box3d& b,
                               Done done, bool keep_crops) {
  Slot sl;
  sl.box = b;
  sl.done = std::move(done);
  const size_t s = slots_.size();
  if (cfg_.sampled()) {
    // GV is zero outside M's range: a box whose centre lies there has nothing to refine from.
    const auto inside = [](double v, const std::array<double, 2>& r) { return v > r[0] && v < r[1]; };
    const double yc = b.y - b.h / 2;
    if (!inside(b.x, gv_range_.x) || !inside(yc, gv_range_.y) || !inside(b.z, gv_range_.z))
      return "centre outside M's volume";
    geometry::gv_grid(b, cfg_, gv_range_, gv_grids_.data() + s * gv_n_);
  } else {
    float* const c[2] = {crops_[0].data() + s * crop_n_, crops_[1].data() + s * crop_n_};
    float* const g[2] = {grids_[0].data() + s * grid_n_, grids_[1].data() + s * grid_n_};
    const std::string why = detail::va_input(b, cfg_, rgb, calib, sl.view, c, g, keep_crops ? sl.crop : nullptr);
    if (!why.empty()) return why;
  }
  slots_.push_back(std::move(sl));
  if (static_cast<int>(slots_.size()) == batch_) flush();
  return "";
}

void BoxRefiner::flush() {
  if (slots_.empty()) return;
  const auto t0 = std::chrono::steady_clock::now();
  if (cfg_.sampled())
    net_->run_sampled(gv_grids_);
  else
    net_->run(crops_[0], crops_[1], grids_[0], grids_[1]);
  const auto ncf = net_->read("ncf"), coords = net_->read("coordinates");
  network_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // Callbacks may submit again (a new batch): take the slots out first.
  std::vector<Slot> run;
  run.swap(slots_);
  for (size_t s = 0; s < run.size(); ++s) {
    const Slot& sl = run[s];
    Result res;
    res.detail = refine_box(sl.box, cfg_, ncf.data() + s * map_n_, coords.data() + s * 18, mode_);
    res.kind = res.detail.kept ? Result::Kind::kRefined : Result::Kind::kFiltered;
    res.x = res.detail.x, res.z = res.detail.z, res.ry = mode_ == PartsMode::kAll ? res.detail.ry : sl.box.ry;
    const Trace tr{ncf.data() + s * map_n_, coords.data() + s * 18, sl.view, sl.crop};
    if (sl.done) sl.done(res, tr);
  }
}

std::vector<BoxRefiner::Result> BoxRefiner::refine(const cv::Mat& left_rgb, const cv::Mat& right_rgb,
                                                   const kitti::Calib& calib,
                                                   const std::vector<geometry::Box3d>& boxes) {
  flush();  // nothing of an earlier stream mixes into this frame's results
  std::vector<Result> out(boxes.size());
  const cv::Mat* rgb[2] = {&left_rgb, &right_rgb};
  for (size_t i = 0; i < boxes.size(); ++i) {
    out[i].x = boxes[i].x, out[i].z = boxes[i].z, out[i].ry = boxes[i].ry;
    out[i].why = submit(rgb, calib, boxes[i], [&out, i](const Result& r, const Trace&) { out[i] = r; });
  }
  flush();
  return out;
}

}  // namespace snvc::refine
