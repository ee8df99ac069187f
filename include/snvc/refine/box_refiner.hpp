// V-A or V-S on the boxes of one frame held in memory (the cascade of `snvc detect --refine va|vs`): per box the
// geometry (V-A: crops and grids of both views; V-S: the grid points in M's volume), batched network runs, the
// filter and the registration (refine/postprocess). Boxes V-A cannot see (behind either camera, outside either
// image) or whose centre lies outside M's volume (V-S) are passed through; the rest are refined or, when their
// part maps fail the filter, kept.
#pragma once
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "snvc/geometry/roi.hpp"
#include "snvc/kitti/calib.hpp"
#include "snvc/model/config.hpp"
#include "snvc/model/safetensors.hpp"
#include "snvc/refine/postprocess.hpp"
#include "snvc/vk/context.hpp"

namespace snvc::model {
class MainNet;
class VernierNet;
}

namespace snvc::refine {

class BoxRefiner {
 public:
  // weights: an snvc-va or snvc-vs weight file (its config from the metadata); batch: proposals per network run;
  // m: for V-S, the M whose geometric volume it samples (built with keep_gv; run it on the frame before refine()).
  BoxRefiner(vk::Context& ctx, const model::SafeTensors& weights, int batch, const model::MainNet* m = nullptr);
  ~BoxRefiner();
  BoxRefiner(const BoxRefiner&) = delete;
  BoxRefiner& operator=(const BoxRefiner&) = delete;

  const model::Config& config() const { return cfg_; }
  int batch() const { return batch_; }

  struct Result {
    enum class Kind { kRefined, kFiltered, kPassedThrough } kind = Kind::kPassedThrough;
    double x = 0, z = 0, ry = 0;  // refined values (the input's unless kRefined)
    std::string why;              // for kPassedThrough: which view and why
  };
  // left_rgb, right_rgb: 8-bit RGB images (V-S reads M's volume instead: they may be empty); one result per box,
  // in order.
  std::vector<Result> refine(const cv::Mat& left_rgb, const cv::Mat& right_rgb, const kitti::Calib& calib,
                             const std::vector<geometry::Box3d>& boxes, PartsMode mode = PartsMode::kAll);
  double network_seconds() const { return network_s_; }  // inside VernierNet::run, all calls so far

 private:
  vk::Context& ctx_;
  model::Config cfg_;
  int batch_;
  geometry::VolumeRange gv_range_;  // V-S: M's volume
  std::unique_ptr<model::VernierNet> net_;
  double network_s_ = 0;
};

}  // namespace snvc::refine
