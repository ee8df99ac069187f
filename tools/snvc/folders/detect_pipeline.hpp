// The `snvc detect` folder pipeline (part of the snvc program, not of the library; it runs snvc::Detector per frame): KITTI-layout stereo frames in, coarse 3D boxes from the main-scale network M out.
//   1. check every input first (split, images present, calibrations readable), so malformed input fails before
//      any output is written;
//   2. read the weights (config from the file's metadata, model "snvc-m") and build M for one frame;
//   3. per frame: left/right image -> resize by image_scale, keep the bottom crop_rows rows, normalise, zero-pad
//      right/bottom to input_hw (prepare_frame); plane shifts and world grid from P2 (main_geometry); run M;
//      post-process (detect/postprocess.hpp); write <out>/<id>.txt (KITTI label lines with scores), optionally
//      the depth map (16-bit PNG, KITTI depth convention) and a bird's-eye-view picture.
// Every file is written under a temporary name and renamed; on any error the files this run wrote are removed.
#pragma once
#include <Eigen/Core>
#include <functional>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "snvc/detect/cascade_policy.hpp"
#include "snvc/detect/frame_input.hpp"
#include "snvc/kitti/calib.hpp"
#include "snvc/model/main_config.hpp"

namespace snvc::detect {

struct Options {
  std::string data;     // KITTI split folder: image_2/, image_3/, calib/ (label_2/ and velodyne/ drawn if there)
  std::string out;      // label files <id>.txt
  std::string weights;  // snvc weight file of model "snvc-m"; empty with random_weights
  std::optional<uint32_t> random_weights;  // synthesised weights of `preset` (pipeline checks and benchmarks)
  std::string preset = "tiny";             // with random_weights
  std::string split;                       // optional frame ids
  std::optional<double> score;             // overrides the config's score_threshold
  std::optional<int> max_boxes;            // overrides the config's max_boxes
  std::string depth_out;                   // optional folder for <id>.png depth maps
  std::string bev_out;                     // optional folder for <id>_bev.png pictures
  std::string device;
  // The cascade: "none" (M's boxes as they are), "va" (refined by V-A from the images), "vs" (by V-S from M's
  // geometric volume) or "align" (photometric stereo alignment along the viewing ray, no weights), in the same run
  // on the same device, no files in between.
  std::string refine = "none";
  std::string refine_weights;  // snvc-va / snvc-vs weight file (required with refine = "va" / "vs")
  int refine_batch = 4;        // proposals per V run
  RefineBudget budget;
  // Optional cascade policy file (detect/cascade_policy.hpp): its budget replaces `budget`, and it blends M's and
  // V's boxes and rescores them; empty: every refined box takes V's box as it is.
  std::string refine_policy;
};

struct Progress {
  size_t frames_done = 0, frames_total = 0, boxes = 0;
  double elapsed_s = 0;
};

struct Summary {
  size_t frames = 0, boxes = 0;
  double seconds = 0, network_seconds = 0;
  size_t refined = 0, refine_filtered = 0, refine_passed = 0, refine_skipped = 0;  // with refine != "none"
  size_t refine_hidden = 0;  // align: of refine_passed, hidden by other detections
  std::string policy;         // the cascade policy in words (CascadePolicy::str), with refine_policy
  size_t policy_kept = 0;     // boxes in the budget that the policy keeps as M's without running V
  double refine_seconds = 0;  // V's time (network, or alignment on the device and its host work)
  uint64_t activation_bytes = 0;  // the activation arena (liveness-shared)
  std::string device, preset;
};

Summary run(const Options& opt, const std::function<void(const Progress&)>& progress = {});

}  // namespace snvc::detect
