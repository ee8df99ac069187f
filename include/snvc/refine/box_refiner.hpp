// The one batcher of the Vernier networks: V-A or V-S on boxes, their geometry (V-A: crops and grids of both views;
// V-S: the grid points in M's volume), batched network runs, the filter and the registration (refine/postprocess).
// Boxes V-A cannot see (behind either camera, outside either image) or whose centre lies outside M's volume (V-S)
// are not queued (submit says why); the rest come back refined or, when their part maps fail the filter, kept.
// Two ways to use it:
//   - refine(): one frame's boxes, one result per box (the cascade, the public snvc::Refiner);
//   - submit() + flush(): a stream of boxes from many frames, each result delivered to its callback when its batch
//     runs (snvc refine fills every batch across frame boundaries).
// Not thread-safe: one caller at a time.
#pragma once
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "snvc/geometry/roi.hpp"
#include "snvc/kitti/calib.hpp"
#include "snvc/model/config.hpp"
#include "snvc/model/weight_file.hpp"
#include "snvc/refine/postprocess.hpp"
#include "snvc/vk/context.hpp"

namespace snvc::model {
class MainNet;
class VernierNet;
}

namespace snvc::refine {

class BoxRefiner {
 public:
  // weights: V-A or V-S (open_weights); batch: proposals per network run; m: for V-S, the M whose geometric volume it
  // samples (built with keep_gv; run it on the frame before its boxes are submitted, and flush before M's next run).
  BoxRefiner(vk::Context& ctx, const model::WeightFile& weights, int batch, const model::MainNet* m = nullptr,
             PartsMode mode = PartsMode::kAll);
  ~BoxRefiner();
  BoxRefiner(const BoxRefiner&) = delete;
  BoxRefiner& operator=(const BoxRefiner&) = delete;

  const model::Config& config() const { return cfg_; }
  int batch() const { return batch_; }
  PartsMode parts() const { return mode_; }

  struct Result {
    enum class Kind { kRefined, kFiltered, kPassedThrough } kind = Kind::kPassedThrough;
    double x = 0, z = 0, ry = 0;  // refined values (the input's unless kRefined; ry the input's with kCenter)
    std::string why;              // for kPassedThrough: which view and why
    Refinement detail;            // the filter's part confidences, the registration (not for kPassedThrough)
  };
  // What a network run saw for one box, valid only during its callback (for pictures: snvc refine --dump, tools/snvc/folders/refine_dump.hpp).
  struct Trace {
    const float* ncf = nullptr;     // raw part maps [9, N_l, N_w]
    const float* coords = nullptr;  // [9, 2]
    const geometry::ViewGeometry* view = nullptr;  // V-A: both views
    const cv::Mat* crop = nullptr;  // V-A with keep_crops: the two 8-bit RGB crops; else empty
  };
  using Done = std::function<void(const Result&, const Trace&)>;

  // rgb[v]: 8-bit RGB image of view v (V-S reads M's volume instead: may be empty). Queues the box and returns "",
  // or returns why it cannot be refined (nothing queued, `done` never called). A full batch runs at once.
  std::string submit(const cv::Mat* const rgb[2], const kitti::Calib& calib, const geometry::Box3d& box, Done done,
                     bool keep_crops = false);
  void flush();  // runs the queued boxes, if any
  size_t queued() const;

  // One frame: one result per box, in order (kPassedThrough with `why` for those submit() refuses).
  std::vector<Result> refine(const cv::Mat& left_rgb, const cv::Mat& right_rgb, const kitti::Calib& calib,
                             const std::vector<geometry::Box3d>& boxes);
  double network_seconds() const { return network_s_; }  // inside VernierNet::run, all calls so far

 private:
  struct Slot;
  vk::Context& ctx_;
  model::Config cfg_;
  int batch_;
  PartsMode mode_;
  geometry::VolumeRange gv_range_;  // V-S: M's volume
  std::unique_ptr<model::VernierNet> net_;
  size_t crop_n_ = 0, grid_n_ = 0, gv_n_ = 0, map_n_ = 0;
  std::vector<float> crops_[2], grids_[2], gv_grids_;
  std::vector<Slot> slots_;
  double network_s_ = 0;
};

}  // namespace snvc::refine
