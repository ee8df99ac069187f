// The main-scale network M (docs/spec/main_scale.md §3-§8) on the device, for a fixed batch of N frames:
//   backbone on the 2N images (left rows 0..N-1, right N..2N-1; shared weights) -> SPP concat -> F_st (both),
//   F_sem (left) -> plane-sweep volume -> dres0/dres1/hourglass -> classif1 (cost) -> trilinear upsample +
//   depth softmax (P) -> world volume GV_raw = [S_psv, S_cost, S_img * p] sampled at the projected voxel centres
//   -> rpn3d_conv + 3D hourglass -> height pool into BEV channels -> BEV conv + 2D hourglass -> cls / box
//   branches -> bbox_cls [N, A*K, Z, X], bbox_reg [N, K*(6+A), Z, X].
// The per-frame inputs (normalised padded images, plane shifts from f_u*b, the normalised world grid from P2)
// are uploaded by run(); the command buffer is recorded once at construction and replayed.
#pragma once
#include <Eigen/Core>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "snvc/model/graph.hpp"
#include "snvc/model/main_config.hpp"
#include "snvc/model/safetensors.hpp"
#include "snvc/vk/context.hpp"
#include "snvc/vk/recorder.hpp"

namespace snvc::model {

class WeightReader;

struct MainNetOptions {
  bool keep_stages = false;  // keep the intermediate stages readable after run() (parity tests, debugging)
  bool depth_map = false;    // also compute the soft-argmax depth map ("depth")
  bool keep_gv = false;      // keep the geometric volume "gv" [N, C, Z, Y, X] after run() (V-S samples it)
};

// The frame-dependent inputs of M besides the images, computed on the host (docs/spec/main_scale.md §4, §6):
//   shifts [Kc]: plane k's disparity on the stride-4 feature map, f_u * b / (4 z_k), feature pixels;
//   grid3 [Z*Y*X, 3]: (n_u, n_v, n_d) of every voxel centre (point order (iz * Y + iy) * X + ix), with the points
//                     outside the view frustum (any |n| > 1, "valid3" false) moved to -2 so that every sampler
//                     returns exactly 0 there (the spec's multiplication by valid3 and valid2);
//   grid2 [Z*Y*X, 2]: (n_u, n_v) of the same points, likewise.
// P2 is the projection of the network input (scaled and cropped as the config says), fub = f_u * baseline of it.
struct MainGeometry {
  std::vector<float> shifts, grid3, grid2;
};
MainGeometry main_geometry(const MainConfig& cfg, const Eigen::Matrix<double, 3, 4>& P2_input, double fub);

class MainNet {
 public:
  MainNet(vk::Context& ctx, const MainConfig& cfg, const SafeTensors& weights, int batch,
          const MainNetOptions& opt = {});
  // With synthesised weights (WeightReader(seed)): for benchmarks of a preset without a weight file.
  MainNet(vk::Context& ctx, const MainConfig& cfg, uint32_t weight_seed, int batch, const MainNetOptions& opt = {});
  ~MainNet();
  MainNet(const MainNet&) = delete;
  MainNet& operator=(const MainNet&) = delete;

  const MainConfig& config() const { return cfg_; }
  int batch() const { return batch_; }

  // left, right: [N, 3, H, W] normalised, padded images; geometry: one per frame.
  void run(std::span<const float> left, std::span<const float> right, const std::vector<MainGeometry>& geometry);
  // After run(): "bbox_cls", "bbox_reg"; with depth_map "depth" [N, H, W]; with keep_stages also
  // "feat_stereo_left", "feat_stereo_right", "feat_sem", "psv0", "cost", "depth_prob", "gv_raw", "gv", "bev";
  // with keep_gv "gv".
  std::vector<float> read(const std::string& stage) const;
  // A kept stage on the device (stable for the net's lifetime; each run() overwrites it), e.g. "gv" for V-S.
  const vk::Tensor& tensor(const std::string& stage) const;
  vk::Shape stage_shape(const std::string& stage) const;
  std::vector<std::string> stages() const;

  uint64_t arena_bytes() const { return graph_.arena_bytes(); }
  uint64_t unshared_activation_bytes() const { return graph_.unshared_bytes(); }
  Graph::Peak activation_peak() const { return graph_.peak(); }
  size_t dispatches() const { return rec_->dispatches(); }
  const std::vector<vk::DispatchTiming>& timings() const { return rec_->timings(); }
  double macs() const { return macs_; }
  // Per convolution: its MACs and shape, keyed by the label its dispatches carry in timings().
  const std::map<std::string, LayerCost>& layer_costs() const;

  struct Layers;

 private:
  void build(WeightReader& wr, const MainNetOptions& opt);
  vk::Context& ctx_;
  MainConfig cfg_;
  int batch_;
  Graph graph_;
  std::unique_ptr<Layers> layers_;
  std::unique_ptr<vk::Recorder> rec_;
  vk::Tensor images_, shifts_, grid3_, grid2_, depth_labels_;
  std::map<std::string, Graph::Id> stages_;
  double macs_ = 0;
};

}  // namespace snvc::model
