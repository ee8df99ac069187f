// The KITTI object benchmark's metrics, computed as the official devkit computes them
// (cpp/evaluate_object.cpp of devkit_object, and its 3D offline variant evaluate_object_3d_offline.cpp):
// average precision of 2D boxes, average orientation similarity (AOS), bird's-eye-view and 3D boxes, for
// the easy / moderate / hard difficulties, with 41 sampled recall positions reported in both conventions,
// R11 (every 4th sample from recall 0: 11 points) and R40 (the 40 samples after recall 0).
//
// The devkit's rules, reproduced here (see docs/cli.md, "snvc eval", for the full list):
//  - difficulty: ground truth counts when its 2D box height > 40 / 25 / 25 px (the current official
//    evaluate_object.cpp ignores height <= MIN_HEIGHT; its 2017 offline variant used <), occlusion
//    <= 0 / 1 / 2 and truncation <= 0.15 / 0.3 / 0.5; otherwise it is ignored (matched detections are
//    neither TP nor FP);
//  - a match needs overlap strictly greater than 0.7 (Car) or 0.5 (Pedestrian, Cyclist), for every metric;
//  - Van ground truth is ignored for Car, Person_sitting for Pedestrian; other classes are not considered;
//  - detections whose 2D height, truncated to an integer, is below the difficulty's minimum are ignored,
//    whatever their class (they may still absorb a ground truth box);
//  - unmatched detections covering a DontCare area by more than the class's overlap (intersection over the
//    detection's own area / volume) are not false positives;
//  - a class is evaluated for a metric only when at least one detection of it carries that metric's data
//    (2D: left >= 0; BEV: x, z != -1000 and w, l > 0; 3D: x, y, z != -1000 and h, w, l > 0);
//  - AOS is evaluated only when no detection has alpha == -10.
#pragma once
#include <array>
#include <string>
#include <vector>

#include "snvc/kitti/label.hpp"

namespace snvc::eval {

inline constexpr int kSamplePoints = 41;  // the devkit's N_SAMPLE_PTS: recall 0, 1/40, ..., 1
using Curve = std::array<double, kSamplePoints>;

enum class Metric { kImage = 0, kBev = 1, kBox3d = 2 };
inline constexpr int kNumMetrics = 3;
inline constexpr int kNumDifficulties = 3;  // easy, moderate, hard
const char* metric_name(Metric m);          // "2d", "bev", "3d"
const char* difficulty_name(int d);         // "easy", "moderate", "hard"

// One image: its ground truth (label_2) and detections (each with a score), in file order.
struct Frame {
  std::string id;
  std::vector<kitti::Object> gt;
  std::vector<kitti::Object> det;
};

// The classes the devkit evaluates and their minimum overlaps.
struct ClassSpec {
  std::string name;    // Car, Pedestrian, Cyclist
  double min_overlap;  // 0.7, 0.5, 0.5
};
// Looks up a class name (case-insensitive); throws snvc::Error for any other class.
ClassSpec class_spec(const std::string& name);

// AP (in percent) of a 41-point interpolated curve: R11 = mean of samples 0, 4, ..., 40;
// R40 = mean of samples 1..40.
double ap_r11(const Curve& c);
double ap_r40(const Curve& c);

// The devkit's score thresholds: from the scores of the true positives (any order) and the number of valid
// ground truth boxes, the scores whose recalls best approximate 0, 1/40, 2/40, ... (at most 41).
std::vector<double> recall_thresholds(std::vector<double> scores, int n_gt);

// Result of one class, metric and difficulty.
struct CurveResult {
  int n_gt = 0;          // valid ground truth boxes (recall denominator)
  int n_thresholds = 0;  // how many of the 41 samples got a score threshold
  Curve precision{};     // interpolated: max over samples i..40 (0 where no threshold)
  Curve aos{};           // interpolated orientation similarity (image metric, when AOS is evaluated)
  Curve recall{};        // recall reached at each threshold (0 beyond n_thresholds), for reference
  std::vector<double> thresholds;
};

struct ClassResult {
  ClassSpec spec;
  std::array<bool, kNumMetrics> evaluated{};  // the devkit's "detected at least once" rule, per metric
  bool aos_evaluated = false;                 // evaluated[image] and no alpha == -10 anywhere
  std::array<std::array<CurveResult, kNumDifficulties>, kNumMetrics> curves;  // [metric][difficulty]
};

struct EvalResult {
  int frames = 0;
  bool aos_valid = true;  // no detection with alpha == -10
  std::vector<ClassResult> classes;
};

// Evaluates `classes` (names accepted by class_spec) over all frames.
EvalResult evaluate(const std::vector<Frame>& frames, const std::vector<std::string>& classes);

// Loads the frames to evaluate from KITTI label folders. The frame list is every `<id>.txt` in gt_dir, or
// the ids listed in split_file (one per line; blank lines skipped) when split_file is not empty, in which
// case every listed id must have a ground truth file. A frame without a detection file has no detections;
// a detection file whose id has no ground truth file is an error. Ground truth lines must have 15 fields,
// detection lines 16 (with the score); errors name the file and line.
std::vector<Frame> load_frames(const std::string& gt_dir, const std::string& det_dir,
                               const std::string& split_file = "");

}  // namespace snvc::eval
