// The Vernier-scale network V-A (docs/spec/va_model.md §3) on the device, for a fixed batch of N proposals:
//   HRNet on the 2N crops (left crops are rows 0..N-1, right N..2N-1; shared weights) -> grid-sample into the
//   voxel [N, 2w, Nh, Nw, Nl] (left channels first) -> 3D trunk -> foreground head -> gate -> conv4 -> height pool
//   -> BEV -> conv5 -> 2D hourglass -> transpose -> part maps ncf [N, 9, Nl, Nw] -> coordinate head [N, 9, 2].
// V-S (config model "snvc-vs", docs/spec/main_scale.md §14): no HRNet; the voxel is M's GV sampled trilinearly at the
// grid points (run_sampled), and conv4 takes cat(v, vimg_feat(voxel)) ungated (no foreground head).
// The whole batch is one command buffer, recorded once at construction and replayed by run().
#pragma once
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "snvc/model/config.hpp"
#include "snvc/model/graph.hpp"
#include "snvc/model/safetensors.hpp"
#include "snvc/vk/context.hpp"
#include "snvc/vk/recorder.hpp"

namespace snvc::model {

class WeightReader;

struct NetOptions {
  bool keep_stages = false;  // keep feat/voxel/trunk/occupancy readable after run() (parity tests, debugging)
  // V-S only (config model "snvc-vs"): M's geometric volume [1, C, Z, Y, X] that every proposal samples, bound
  // when the commands are recorded (it must outlive the net; MainNet's "gv" with keep_gv, or an uploaded one).
  const vk::Tensor* gv = nullptr;
};

class VernierNet {
 public:
  VernierNet(vk::Context& ctx, const Config& cfg, const SafeTensors& weights, int batch, const NetOptions& opt = {});
  // With synthesised weights (WeightReader(seed)): for benchmarks of a preset without a weight file.
  VernierNet(vk::Context& ctx, const Config& cfg, uint32_t weight_seed, int batch, const NetOptions& opt = {});
  ~VernierNet();
  VernierNet(const VernierNet&) = delete;
  VernierNet& operator=(const VernierNet&) = delete;

  const Config& config() const { return cfg_; }
  int batch() const { return batch_; }
  int64_t points() const { return static_cast<int64_t>(cfg_.grid[0]) * cfg_.grid[1] * cfg_.grid[2]; }

  // crops: [N, 3, S, S] each (normalised RGB); grids: [N, P, 2] grid_sample coordinates (x, y) in [-1, 1].
  void run(std::span<const float> left_crops, std::span<const float> right_crops, std::span<const float> left_grid,
           std::span<const float> right_grid);
  // V-S: gv_grid [N, P, 3] grid_sample coordinates (x, y, z) of the grid points in M's GV (geometry::gv_grid).
  void run_sampled(std::span<const float> gv_grid);
  // After run(): "ncf" [N, 9, Nl, Nw], "coordinates" [N, 9, 2], and with keep_stages also "feat_left",
  // "feat_right" [N, w, S/4, S/4], "voxel", "trunk" [N, dim, Nh, Nw, Nl], "occupancy" [N, 1, Nh, Nw, Nl].
  std::vector<float> read(const std::string& stage) const;
  vk::Shape stage_shape(const std::string& stage) const;

  uint64_t arena_bytes() const { return graph_.arena_bytes(); }        // peak activations (liveness-shared)
  uint64_t unshared_activation_bytes() const { return graph_.unshared_bytes(); }
  Graph::Peak activation_peak() const { return graph_.peak(); }
  size_t dispatches() const { return rec_->dispatches(); }
  const std::vector<vk::DispatchTiming>& timings() const { return rec_->timings(); }
  double macs() const { return macs_; }  // convolution MACs of one batch
  // Per convolution: its MACs and shape, keyed by the label its dispatches carry in timings().
  const std::map<std::string, LayerCost>& layer_costs() const;

  struct Layers;  // the layer objects (weights on the device) the recorded commands use

 private:
  void build(WeightReader& wr, const NetOptions& opt);
  vk::Context& ctx_;
  Config cfg_;
  int batch_;
  Graph graph_;
  std::unique_ptr<Layers> layers_;
  std::unique_ptr<vk::Recorder> rec_;
  vk::Tensor crops_, left_grid_, right_grid_, gv_grid_, coord_maps_;
  std::map<std::string, Graph::Id> stages_;
  double macs_ = 0;
};

}  // namespace snvc::model
