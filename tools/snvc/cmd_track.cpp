// snvc track: KITTI tracking-layout stereo sequences in, tracked 3D boxes out (one KITTI tracking file per sequence):
// M detects on key frames, V-A follows every track in between.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "command.hpp"
#include "folders/track_pipeline.hpp"
#include "shipped_files.hpp"
#include "snvc/error.hpp"

namespace {

constexpr const char* kUsage =
    R"(usage: snvc track --data DIR --out DIR [--sequences S,S,...] [--max-frames N] [--key-every K]
                  [--refine align|va|none] [--weights FILE] [--refine-weights FILE] [--refine-batch N]
                  [--refine-above M] [--refine-depth-noise F] [--min-confidence C] [--temporal on|off]
                  [--birth-score S] [--min-score S] [--detections DIR] [--detections-out DIR] [--device D]

Tracks cars through stereo sequences (docs/tracking.md). Each track is a constant-velocity Kalman filter of its
footprint centre in the ground plane, with the box's size and heading. On key frames the main-scale network M
detects and its boxes are associated to the tracks' predictions (Hungarian assignment on gated centre distances):
matched tracks are updated, good unmatched boxes start tracks, tracks missed too often end (a track missed on up to
2 key frames in a row keeps its id when it is found again). On the other frames each track's predicted box is
measured on the new frame: by default photometric alignment moves it along its viewing ray to where the left and
right images agree (depth), then across the ray to where the left image agrees with the previous frame's (no
network); with --refine va the Vernier network V-A measures it on the new frame's crops. A track V fails on (too
few visible points; V-A's part maps filtered, out of view, or below --min-confidence) is hidden and the next frame
becomes a key frame.

options:
  --data DIR          KITTI tracking split folder: image_02/SSSS/NNNNNN.png (left), image_03/SSSS/ (right),
                      calib/SSSS.txt (P2, P3), frames numbered from 000000 without a gap, 10 Hz
  --out DIR           output folder (created when missing): SSSS.txt per sequence, KITTI tracking lines
                      `frame id Car -1 -1 alpha x1 y1 x2 y2 h w l x y z ry score` (2D box = the projected 3D box,
                      clipped; score = the track's last detection score), as `snvc eval --tracking` reads them
  --sequences S,...   only these sequences (default: every image_02/ folder)
  --max-frames N      only the first N frames of each sequence
  --key-every K       M on frames 0, K, 2K, ... (and on the frame after V failed on a track); 1: M on every frame.
                      Default 5
  --refine va|align|none
                      align (default): photometric stereo alignment moves each track's predicted box along its
                      viewing ray, then temporal alignment across it (no weights; a box showing under 20 points
                      is a V failure); va: V-A follows the tracks between key frames; none: they follow their
                      motion model
  --weights FILE      M's weights (model "snvc-m"). Default: SNVC_M_WEIGHTS, else the shipped
                      weights/snvc-m-tiny-synthetic.safetensors (synthetic scenes only)
  --refine-weights FILE
                      V-A's weights (model "snvc-va"). Default: SNVC_WEIGHTS, else the shipped
                      weights/snvc-va-tiny-synthetic.safetensors (synthetic scenes only)
  --refine-batch N    proposals per V-A run (default 1: a frame has a few tracks, and a part-filled batch costs
                      as much as a full one)
  --refine-above M    V measures a track only while its predicted position is uncertain by at least M metres
                      (the Kalman filter's largest standard deviation; young tracks, tracks coasting for long);
                      the others follow their motion model. Default 0: every track on every frame between key
                      frames
  --refine-depth-noise F
                      V's box counts in the Kalman update with F times M's noise along the viewing ray (its depth)
                      and M's noise across it (default 0.3 with align: it measures depth; 10 with va: V-A barely
                      corrects depth, and its boxes become the next proposals)
  --min-confidence C  with --refine va: V-A's centre-part confidence (its map maximum) below C is a failure
                      (default 0: only the filter)
  --temporal on|off   with --refine align: each aligned box also moves across its viewing ray to where the left
                      image matches the previous frame's left image on the track's previous box (default on)
  --birth-score S     an unmatched detection scoring at least S starts a track (default 0.35 with --refine align
                      and K > 1: a car missed on a key frame waits K frames for the next one; 0.4 otherwise)
  --min-score S       detections below S are ignored (default 0.3: M's weaker boxes are metres off)
  --detections DIR    read M's boxes from DIR/SSSS/NNNNNN.txt (KITTI object labels with scores, as --detections-out
                      or `snvc detect` writes them; any detector's) instead of running M; every regular key frame
                      needs its file
  --detections-out DIR
                      also write M's boxes of every key frame there (DIR/SSSS/NNNNNN.txt)
  --device D          Vulkan device: an index from `snvc devices` or a substring of its name
  -h, --help          this text

Every input is checked (each image decoded once) before a network is built. Files are written under a temporary
name and renamed; on any error the files this run wrote are removed. Progress goes to standard error when it is a
terminal; a one-line summary to standard output (frames per second, M's runs and V's proposals with their network
time per frame). Exit codes: 0 success, 2 usage error, 1 any other error (the message names the file and line).)";

constexpr const char* kShippedM = "snvc-m-tiny-synthetic.safetensors";
constexpr const char* kShippedVA = "snvc-va-tiny-synthetic.safetensors";

int usage_error(const std::string& m) { return snvc::cli::usage_error("track", m); }

using snvc::cli::parse_double;


int run_track(const std::vector<std::string>& args) {
  if (snvc::cli::wants_help(args)) {
    std::printf("%s\n", kUsage);
    return 0;
  }
  snvc::track::Options o;
  bool temporal_given = false;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a != "--data" && a != "--out" && a != "--sequences" && a != "--max-frames" && a != "--key-every" &&
        a != "--refine" && a != "--weights" && a != "--refine-weights" && a != "--refine-batch" &&
        a != "--min-confidence" && a != "--refine-above" && a != "--refine-depth-noise" &&
        a != "--birth-score" && a != "--min-score" && a != "--temporal" &&
        a != "--detections" && a != "--detections-out" && a != "--device")
      return usage_error("unknown argument '" + a + "'");
    if (i + 1 >= args.size() || args[i + 1].empty()) return usage_error(a + " needs a value");
    const std::string& v = args[++i];
    double d = 0;
    auto integer = [&](double lo, double hi) { return parse_double(v, d) && d >= lo && d <= hi && d == std::floor(d); };
    if (a == "--data")
      o.data = v;
    else if (a == "--out")
      o.out = v;
    else if (a == "--weights")
      o.weights = v;
    else if (a == "--refine-weights")
      o.refine_weights = v;
    else if (a == "--detections")
      o.detections = v;
    else if (a == "--detections-out")
      o.detections_out = v;
    else if (a == "--device")
      o.device = v;
    else if (a == "--sequences") {
      o.sequences = snvc::cli::split_commas(v);
      for (const auto& s : o.sequences)
        if (s.empty() || s.find('/') != std::string::npos || s == "." || s == "..")
          return usage_error("--sequences: '" + v + "' is not a comma-separated list of sequence names");
    } else if (a == "--max-frames") {
      if (!integer(1, 1e7)) return usage_error("--max-frames: '" + v + "' is not a positive integer");
      o.max_frames = static_cast<int>(d);
    } else if (a == "--key-every") {
      if (!integer(1, 1e6)) return usage_error("--key-every: '" + v + "' is not a positive integer");
      o.key_every = static_cast<int>(d);
    } else if (a == "--refine") {
      if (v != "va" && v != "align" && v != "none")
        return usage_error("--refine: '" + v + "' is not va, align or none");
      o.refine = v;
    } else if (a == "--refine-batch") {
      if (!integer(1, 4096)) return usage_error("--refine-batch: '" + v + "' is not an integer in 1..4096");
      o.refine_batch = static_cast<int>(d);
    } else if (a == "--refine-above") {
      if (!parse_double(v, d) || d < 0) return usage_error("--refine-above: '" + v + "' is not a distance >= 0");
      o.refine_above = d;
    } else if (a == "--temporal") {
      if (v != "on" && v != "off") return usage_error("--temporal: '" + v + "' is not on or off");
      o.temporal = v == "on";
      temporal_given = true;
    } else if (a == "--refine-depth-noise") {
      if (!parse_double(v, d) || !(d > 0) || d > 1e6)
        return usage_error("--refine-depth-noise: '" + v + "' is not a factor > 0");
      o.refine_depth_noise = d;
    } else if (a == "--min-confidence") {
      if (!parse_double(v, d)) return usage_error("--min-confidence: '" + v + "' is not a number");
      o.min_confidence = d;
    } else if (a == "--birth-score") {
      if (!parse_double(v, d) || d < 0 || d > 1) return usage_error("--birth-score: '" + v + "' is not in [0, 1]");
      o.birth_score = d;
    } else if (a == "--min-score") {
      if (!parse_double(v, d) || d < 0 || d > 1) return usage_error("--min-score: '" + v + "' is not in [0, 1]");
      o.tracker.min_score = d;
    }
  }
  if (o.data.empty() || o.out.empty()) return usage_error("--data and --out are required");
  if (!o.detections.empty() && !o.weights.empty()) return usage_error("give --weights or --detections, not both");
  if (!o.detections.empty() && !o.detections_out.empty())
    return usage_error("--detections-out writes M's boxes; with --detections M does not run");
  if (o.refine != "va" && !o.refine_weights.empty()) return usage_error("--refine-weights goes with --refine va");
  if (o.refine == "none" && o.refine_above > 0) return usage_error("--refine-above goes with --refine va|align");
  if (o.refine == "none" && o.refine_depth_noise) return usage_error("--refine-depth-noise goes with --refine va|align");
  if (o.refine != "align" && temporal_given) return usage_error("--temporal goes with --refine align");
  using snvc::cli::default_weights;
  if (o.detections.empty() && !default_weights(o.weights, "SNVC_M_WEIGHTS", kShippedM, "track", "--weights")) return 2;
  if (o.refine == "va" && !default_weights(o.refine_weights, "SNVC_WEIGHTS", kShippedVA, "track", "--refine-weights"))
    return 2;

  const bool tty = ::isatty(2);
  bool shown = false;
  auto progress = [&](const snvc::track::Progress& p) {
    if (!tty) return;
    std::fprintf(stderr, "\r\033[Ksequence %s (%zu/%zu): frame %d/%d, %zu key frames, %zu V proposals", p.sequence.c_str(),
                 p.sequences_done + 1, p.sequences_total, p.frame, p.frames, p.detector_runs, p.refined);
    std::fflush(stderr);
    shown = true;
  };
  snvc::track::Summary s;
  try {
    s = snvc::track::run(o, progress);
  } catch (...) {
    if (shown) std::fprintf(stderr, "\n");
    throw;
  }
  if (shown) std::fprintf(stderr, "\n");
  const double per_frame = s.frames ? 1e3 / static_cast<double>(s.frames) : 0.0;
  const char* v = o.refine == "align" ? "alignment" : "V-A";
  std::printf("tracked %zu sequence%s, %zu frames (%.2f frames/s): %zu tracks, %zu rows; %zu key frames (%s, "
              "%.0f ms per frame in M), %zu %s proposals (%zu failed, %.0f ms per frame in %s); %.0f ms per frame "
              "in the networks%s%s\n",
              s.sequences, s.sequences == 1 ? "" : "s", s.frames, s.seconds > 0 ? s.frames / s.seconds : 0.0, s.tracks,
              s.rows, s.detector_runs, o.detections.empty() ? "M" : "detections read", per_frame * s.detector_seconds,
              s.refined + s.refine_failed, v, s.refine_failed, per_frame * s.refine_seconds, v,
              per_frame * (s.detector_seconds + s.refine_seconds), s.device.empty() ? "" : ", on ",
              s.device.c_str());
  return 0;
}

const snvc::cli::Register kRegister{snvc::cli::Command{
    "track", "track cars through stereo sequences: M on key frames, V-A following the tracks (KITTI tracking out)",
    run_track}};

}  // namespace
