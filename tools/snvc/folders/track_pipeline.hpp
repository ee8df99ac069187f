// The `snvc track` folder pipeline (part of the snvc program; it runs snvc::Detector, snvc::Refiner and
// track::Tracker per frame): KITTI tracking-layout stereo sequences in, one KITTI tracking file per sequence out.
//   1. check every input first (sequences, every frame's image pair decoded once, calibrations, detection files),
//      so that malformed input fails before any network is built or any output written;
//   2. build M (unless detections are read from files) and V (V-A with refine "va", the aligner with "align");
//   3. per sequence, per frame: key frames (every key_every-th, and the frame after V failed on a track) get M's
//      detections, associated to the tracks; on the other frames V measures each live track's predicted box (or,
//      with refine "none", the tracks coast on their motion model); the frame's confirmed tracks are the output rows.
// Every file is written under a temporary name and renamed; on any error the files this run wrote are removed.
#pragma once
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "snvc/track/tracker.hpp"

namespace snvc::track {

struct Options {
  std::string data;  // tracking split folder: image_02/SSSS/NNNNNN.png, image_03/SSSS/, calib/SSSS.txt
  std::string out;   // <out>/SSSS.txt
  std::vector<std::string> sequences;  // empty: every image_02/ folder
  std::optional<int> max_frames;       // only the first N frames of each sequence
  int key_every = 5;                   // M on frames 0, k, 2k, ... (1: every frame)
  std::string refine = "align";  // "align": stereo and temporal alignment of each track's predicted box
                                 // (refine/stereo_align.hpp); "va": V-A follows the tracks between key frames;
                                 // "none": motion only
  std::string weights;                 // M (snvc-m); unused with detections
  std::string refine_weights;          // V-A (snvc-va)
  int refine_batch = 1;  // a frame has a few tracks, and on lavapipe a batch costs its size whether full or not
  double refine_above = 0;  // V measures a track only when its predicted position is this uncertain (metres)
  double min_confidence = 0;  // V's centre-part confidence below this counts as a V failure
  // With refine "align": each aligned box also moves across its viewing ray to where this frame's left image agrees
  // with the previous frame's on the track's previous box (StereoAligner::follow; docs/tracking.md).
  bool temporal = true;
  // V's noise along the ray, times M's (tracker.refiner's along0/along2 are then set from tracker.detector's); unset:
  // 0.3 with "align" (it measures depth), 10 with "va" (tracker.refiner's default). Tuned: docs/tracking.md.
  std::optional<double> refine_depth_noise;
  // Unset: 0.35 with "align" and key_every > 1 (a car missed on a key frame waits key_every frames), else
  // tracker.birth_score (0.4). Tuned: docs/tracking.md.
  std::optional<double> birth_score;
  std::string detections;      // read M's boxes from <detections>/SSSS/NNNNNN.txt (KITTI object labels with scores)
  std::string detections_out;  // write M's boxes there
  std::string device;
  TrackerOptions tracker;
};

struct Progress {
  std::string sequence;
  size_t sequences_done = 0, sequences_total = 0;
  int frame = 0, frames = 0;
  size_t detector_runs = 0, refined = 0;
};

struct Summary {
  size_t sequences = 0, frames = 0, rows = 0, tracks = 0;
  size_t detector_runs = 0;            // key frames (M run or detections read)
  size_t refined = 0, refine_failed = 0;  // V's proposals: measured / failed (filtered, unseen, low confidence)
  double detector_seconds = 0, refine_seconds = 0, seconds = 0;  // M's and V's network time; the whole run
  std::string device;
};

Summary run(const Options& opt, const std::function<void(const Progress&)>& progress = {});

}  // namespace snvc::track
