// snvc's public API: the Stereo Neural Vernier Caliper in memory, no folders, no files but the weights.
//
//   snvc::Refiner refiner("weights/va-tiny.safetensors");            // V-A: refines given 3D boxes
//   auto out = refiner.refine(left, right, calib, boxes);            // cv::Mat (BGR) or snvc::ImageView
//   snvc::Detector detector("weights/m-tiny.safetensors", options);  // M, optionally the cascade M -> V
//   auto boxes = detector.detect(left, right, calib);
//
// Images: 8-bit 3-channel, left = KITTI image_2 (P2), right = image_3 (P3), equal sizes, rectified. A cv::Mat is
// taken as OpenCV holds it (BGR, cv::imread's order); an ImageView names its channel order and row stride, for
// callers without OpenCV types. Boxes are KITTI label fields (kitti::Object: camera frame, metres, radians).
//
// Lifetime and threads: a Refiner or Detector owns its Vulkan device context, its network and its device memory
// from construction (where the weights are read and checked and the network is built: seconds on lavapipe) to
// destruction. One object serves one call at a time: calls from several threads must be serialised by the
// caller. Separate objects share nothing and may run concurrently on separate threads. Images and boxes are only
// read during the call; results are owned by the caller.
//
// Errors: every failure is an snvc::Error (snvc/error.hpp) whose message names the cause: the file and tensor of
// bad weights, the box index of a bad box, the image of a bad size, the Vulkan call that failed.
#pragma once
#include <cstddef>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "snvc/error.hpp"
#include "snvc/kitti/calib.hpp"
#include "snvc/kitti/label.hpp"
#include "snvc/model/weight_file.hpp"

namespace snvc {

// An 8-bit, 3-channel image in the caller's memory: pixel (x, y) channel c at data[y * stride + 3 * x + c].
struct ImageView {
  enum class Order { kRGB, kBGR };
  const uint8_t* data = nullptr;
  int width = 0, height = 0;
  size_t stride = 0;  // bytes per row, >= 3 * width
  Order order = Order::kRGB;
};

using Box = kitti::Object;  // type, truncated, occluded, alpha, box2d, h, w, l, x, y, z, ry, score
using Calibration = kitti::Calib;
using model::open_weights;  // path -> kind (M, V-A, V-S), config and tensors, checked (snvc/model/weight_file.hpp)
using model::WeightFile;
using model::WeightKind;

struct RefinerOptions {
  std::string device;     // Vulkan device: index or name substring; empty: $SNVC_DEVICE, else the first device
  int batch = 4;          // proposals per network run (the network is built for this batch)
  bool center_only = false;  // the paper's centre-only ablation: x and z refined, ry kept
  // V-S only: the main-scale network M (weights of model "snvc-m") whose geometric volume V-S samples; each
  // refine() call then runs M on the frame first.
  std::string main_weights;
};

// The outcome for one input box, in input order.
struct RefinedBox {
  enum class Status {
    kRefined,   // V's box: x, z, ry and alpha replaced
    kFiltered,  // V ran, its part maps failed the filter (a value outside [-1, 2]): the input box
    kNotSeen,   // V cannot see the box (behind a camera, outside an image): the input box, `why` says which
  };
  Status status = Status::kNotSeen;
  Box box;                    // the refined box, or the input box unchanged
  std::string why;            // kNotSeen: the reason, naming the view
  std::vector<double> part_confidence;  // V ran: the 9 parts' raw map maxima (centre, then the 8 BEV corners)
  double rotation = 0;        // V ran: the registration's rotation, radians
};

const char* status_name(RefinedBox::Status s);  // "refined", "filtered", "not seen"

// V-A or V-S: refines given 3D boxes. V-A (model "snvc-va") samples features of crops of both images; V-S (model
// "snvc-vs") samples M's geometric volume, so it needs RefinerOptions::main_weights and runs M on each frame (boxes
// whose centre lies outside M's volume come back kNotSeen).
class Refiner {
 public:
  explicit Refiner(const std::string& weights, const RefinerOptions& options = {});
  ~Refiner();
  Refiner(Refiner&&) noexcept;
  Refiner& operator=(Refiner&&) noexcept;

  // Boxes must have positive h, w, l and finite fields; snvc::Error naming the box index otherwise.
  std::vector<RefinedBox> refine(const cv::Mat& left_bgr, const cv::Mat& right_bgr, const Calibration& calib,
                                 const std::vector<Box>& boxes);
  std::vector<RefinedBox> refine(const ImageView& left, const ImageView& right, const Calibration& calib,
                                 const std::vector<Box>& boxes);

  const model::Config& config() const;
  std::string device() const;      // the Vulkan device's name
  double network_seconds() const;  // time inside the network, all calls so far

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct DetectorOptions {
  std::string device;               // as RefinerOptions::device
  std::optional<double> score;      // overrides the weights' score threshold, in [0, 1)
  std::optional<int> max_boxes;     // overrides the weights' box limit, >= 1
  bool depth_map = false;           // keep each frame's depth map (last_depth_map)
  // The cascade: V-A or V-S weights (empty: M's boxes as they are), V's batch, which boxes V refines ("all",
  // "beyond:METRES", "top:K", "time:MILLISECONDS") and an optional policy file that replaces the budget and blends
  // M's and V's boxes (docs/cascade.md).
  std::string refine_weights;
  // The cascade's V without weights: photometric stereo alignment of the boxes along the viewing ray
  // (refine/stereo_align.hpp); excludes refine_weights, takes the same budget and policy.
  bool refine_align = false;
  int refine_batch = 4;
  std::string refine_budget = "all";
  std::string refine_policy;
};

// Counts over all detect() calls so far.
struct DetectorStats {
  size_t frames = 0, boxes = 0;
  size_t refined = 0, filtered = 0, not_seen = 0, outside_budget = 0, kept_by_policy = 0;
  size_t hidden = 0;  // --refine align: of not_seen, the boxes other detections hide (policy: hidden_score)
  double network_seconds = 0, refine_seconds = 0;
};

// M (weights of model "snvc-m"), optionally followed by V: 3D boxes from a stereo pair, descending score.
class Detector {
 public:
  explicit Detector(const std::string& weights, const DetectorOptions& options = {});
  // Synthesised weights of a preset ("tiny", "S", "D") from a seed: for pipeline checks and benchmarks.
  static Detector random(const std::string& preset, uint32_t seed, const DetectorOptions& options = {});
  ~Detector();
  Detector(Detector&&) noexcept;
  Detector& operator=(Detector&&) noexcept;

  std::vector<Box> detect(const cv::Mat& left_bgr, const cv::Mat& right_bgr, const Calibration& calib);
  std::vector<Box> detect(const ImageView& left, const ImageView& right, const Calibration& calib);

  // With depth_map: the last frame's depth at the image size, CV_16U, KITTI's convention (metres * 256, 0 = none).
  const cv::Mat& last_depth_map() const;
  const model::MainConfig& config() const;
  std::string policy() const;  // the cascade policy in words; empty without refine_policy
  std::string device() const;
  uint64_t activation_bytes() const;  // M's activation arena
  const DetectorStats& stats() const;

 private:
  struct Impl;
  explicit Detector(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// KITTI's metrics for label folders (snvc eval): gt_dir/<id>.txt against det_dir/<id>.txt, over the ids of
// split_file (empty: every ground-truth file), for the given classes. Returns the JSON document of
// `snvc eval --json` (docs/cli.md).
std::string evaluate_json(const std::string& gt_dir, const std::string& det_dir, const std::string& split_file = "",
                          const std::vector<std::string>& classes = {"Car", "Pedestrian", "Cyclist"});

}  // namespace snvc
