// snvc detect: KITTI stereo frames in, coarse 3D boxes from the main-scale network M out (KITTI labels with scores).
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "command.hpp"
#include "shipped_files.hpp"
#include "folders/detect_pipeline.hpp"
#include "snvc/error.hpp"

namespace {

constexpr const char* kUsage =
    R"(usage: snvc detect --data DIR --out DIR [--weights FILE | --random-weights SEED [--preset tiny|S|D]]
                   [--split FILE] [--score S] [--max-boxes N] [--depth-out DIR] [--bev-out DIR] [--device D]
                   [--refine none|va|vs|align] [--refine-weights FILE] [--refine-budget POLICY] [--refine-batch N]
                   [--refine-policy FILE|none]

Detects 3D boxes in KITTI stereo frames with the main-scale network M (DSGN-style: a plane-sweep volume, a
depth head, a 3D world volume, a bird's-eye-view hourglass and an anchor head; docs/spec/main_scale.md). The boxes
are the proposals `snvc refine` takes.

options:
  --data DIR          KITTI split folder with image_2/ (left), image_3/ (right), calib/ (P2, P3); label_2/ and
                      velodyne/ are drawn in the --bev-out pictures when present
  --out DIR           output folder (created when missing): <id>.txt per frame, one KITTI label line per box,
                      `Car -1.00 -1 alpha x1 y1 x2 y2 h w l x y z ry score` (2D box = the projected 3D box,
                      clipped to the image; y = bottom centre), highest score first
  --weights FILE      snvc weight file of model "snvc-m" (.safetensors; the config is read from its metadata).
                      Default: SNVC_M_WEIGHTS, else the shipped weights/snvc-m-tiny-synthetic.safetensors (trained
                      on synthetic scenes only; real KITTI images need weights trained on KITTI, e.g. a DSGN
                      checkpoint converted with tools/convert_dsgn.py, preset D)
  --random-weights SEED
                      no weight file: synthesised weights of --preset (pipeline checks and timing only; the boxes
                      mean nothing)
  --preset NAME       with --random-weights: tiny (default; R-tiny, 128x416 input), S (SNVC's 60 m range) or D
                      (DSGN's car model; ~4 TFLOP per frame and ~2 GiB of device memory: a GPU configuration)
  --split FILE        only the frame ids listed in FILE (one per line); default every image_2/<id>.png
  --score S           score threshold (default: the config's, 0.05)
  --max-boxes N       at most N boxes per frame after NMS (default: the config's, 30)
  --depth-out DIR     also write <id>.png: the depth map at the image size, 16-bit, KITTI depth convention
                      (value = depth in metres * 256, 0 = none)
  --bev-out DIR       also write <id>_bev.png: a bird's-eye view with the detections (yellow) and the ground truth
                      (green, when label_2/ exists)
  --device D          Vulkan device: an index from `snvc devices` or a substring of its name
  --refine none|va|vs|align
                      the cascade: the detections are refined in the same run (one device, no files in between;
                      x, z, rotation_y and alpha of a refined box change) by the Vernier network V-A (va: from crops
                      of both images), V-S (vs: from M's own geometric volume, no second image network; boxes
                      centred outside M's volume pass through) or by photometric stereo alignment (align: no
                      network, no weights; each box moves along its viewing ray, by at most 0.4 + 0.06 z metres,
                      to where both images agree on its visible faces, leaving out what the frame's other
                      detections hide; x and z change; boxes showing under 20 points pass through). Default none
  --refine-weights FILE
                      V weights. Default for va: SNVC_WEIGHTS, else the shipped
                      weights/snvc-va-tiny-synthetic.safetensors; for vs: SNVC_VS_WEIGHTS, else the shipped
                      weights/snvc-vs-tiny-synthetic.safetensors (trained on the shipped M's volume). Both are
                      synthetic-domain models. Not with --refine align
  --refine-budget POLICY
                      which detections are refined, highest score first: all (the default without a policy),
                      beyond:M (depth z > M metres), top:K (the K best), time:MS (batches while the frame's V time
                      stays under MS milliseconds; the first batch always runs)
  --refine-batch N    proposals per V run (default 4; --refine align runs a frame's boxes at once)
  --refine-policy FILE|none
                      a cascade policy calibrated on held-out frames (tools/cascade_policy.py; docs/cascade.md):
                      its budget, which share of V's move each box takes (by M's score and depth), how V's
                      disagreement with M lowers the box's score and (align) how much a box hidden behind other
                      detections keeps of its score. Default with no --refine-budget and the default
                      M weights: for --refine va with the default V-A weights the shipped
                      weights/cascade-policy-va-tiny.json, for --refine align the shipped
                      weights/cascade-policy-align-tiny.json; otherwise none (every box the budget selects
                      takes V's box, scores unchanged). A policy file and --refine-budget exclude each other
  -h, --help          this text

Files are written under a temporary name and renamed; on any error the files this run wrote are removed.
Progress goes to standard error when it is a terminal; a one-line summary to standard output. Exit codes:
0 success, 2 usage error, 1 any other error (the message names the file and line, or the tensor).

The shipped files named above are looked up in SNVC_WEIGHTS_DIR when it is set, else in share/snvc/weights/ of an
installed snvc (cmake --install), else in weights/ of the source tree this program was built from.)";

constexpr const char* kShippedM = "snvc-m-tiny-synthetic.safetensors";
constexpr const char* kShippedVA = "snvc-va-tiny-synthetic.safetensors";
constexpr const char* kShippedVS = "snvc-vs-tiny-synthetic.safetensors";
constexpr const char* kShippedPolicy = "cascade-policy-va-tiny.json";
constexpr const char* kShippedAlignPolicy = "cascade-policy-align-tiny.json";

int usage_error(const std::string& m) { return snvc::cli::usage_error("detect", m); }

using snvc::cli::parse_double;

int run_detect(const std::vector<std::string>& args) {
  if (snvc::cli::wants_help(args)) {
    std::printf("%s\n", kUsage);
    return 0;
  }
  snvc::detect::Options o;
  bool preset_given = false, budget_given = false;
  std::string policy_arg;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a != "--data" && a != "--out" && a != "--weights" && a != "--random-weights" && a != "--preset" &&
        a != "--split" && a != "--score" && a != "--max-boxes" && a != "--depth-out" && a != "--bev-out" &&
        a != "--device" && a != "--refine" && a != "--refine-weights" && a != "--refine-budget" &&
        a != "--refine-batch" && a != "--refine-policy")
      return usage_error("unknown argument '" + a + "'");
    if (i + 1 >= args.size() || args[i + 1].empty()) return usage_error(a + " needs a value");
    const std::string& v = args[++i];
    double d = 0;
    if (a == "--data")
      o.data = v;
    else if (a == "--out")
      o.out = v;
    else if (a == "--weights")
      o.weights = v;
    else if (a == "--split")
      o.split = v;
    else if (a == "--depth-out")
      o.depth_out = v;
    else if (a == "--bev-out")
      o.bev_out = v;
    else if (a == "--device")
      o.device = v;
    else if (a == "--refine") {
      if (v != "none" && v != "va" && v != "vs" && v != "align")
        return usage_error("--refine: '" + v + "' is not none, va, vs or align");
      o.refine = v;
    } else if (a == "--refine-weights")
      o.refine_weights = v;
    else if (a == "--refine-policy")
      policy_arg = v;
    else if (a == "--refine-budget") {
      budget_given = true;
      try {
        o.budget = snvc::detect::RefineBudget::parse(v);
      } catch (const snvc::Error& e) {
        return usage_error(e.what());
      }
    } else if (a == "--refine-batch") {
      if (!parse_double(v, d) || d < 1 || d != std::floor(d) || d > 4096)
        return usage_error("--refine-batch: '" + v + "' is not an integer in 1..4096");
      o.refine_batch = static_cast<int>(d);
    }
    else if (a == "--preset") {
      if (v != "tiny" && v != "S" && v != "D") return usage_error("--preset: '" + v + "' is not tiny, S or D");
      o.preset = v, preset_given = true;
    } else if (a == "--random-weights") {
      if (!parse_double(v, d) || d < 0 || d != std::floor(d) || d > 4294967295.0)
        return usage_error("--random-weights: '" + v + "' is not a non-negative integer seed");
      o.random_weights = static_cast<uint32_t>(d);
    } else if (a == "--score") {
      if (!parse_double(v, d) || d < 0 || d >= 1) return usage_error("--score: '" + v + "' is not in [0, 1)");
      o.score = d;
    } else if (a == "--max-boxes") {
      if (!parse_double(v, d) || d < 1 || d != std::floor(d) || d > 100000)
        return usage_error("--max-boxes: '" + v + "' is not a positive integer");
      o.max_boxes = static_cast<int>(d);
    }
  }
  if (o.data.empty() || o.out.empty()) return usage_error("--data and --out are required");
  if (!o.weights.empty() && o.random_weights)
    return usage_error("give one of --weights FILE and --random-weights SEED, not both");
  using snvc::cli::default_weights;
  if (!o.random_weights && !default_weights(o.weights, "SNVC_M_WEIGHTS", kShippedM, "detect", "--weights")) return 2;
  if (o.refine == "align" && !o.refine_weights.empty())
    return usage_error("--refine-weights goes with --refine va|vs (align has no weights)");
  if (o.refine != "none" && o.refine != "align" &&
      !default_weights(o.refine_weights, o.refine == "va" ? "SNVC_WEIGHTS" : "SNVC_VS_WEIGHTS",
                       o.refine == "va" ? kShippedVA : kShippedVS, "detect", "--refine-weights"))
    return 2;
  if (!policy_arg.empty() && o.refine == "none") return usage_error("--refine-policy goes with --refine va|vs|align");
  if (!policy_arg.empty() && policy_arg != "none" && budget_given)
    return usage_error("give --refine-budget or --refine-policy, not both (a policy has its own budget)");
  // The shipped policy belongs to the shipped M and V-A: it is the default only when both are the defaults.
  const std::string shipped_policy = snvc::cli::shipped_weights(kShippedPolicy);
  if (policy_arg.empty() && o.refine == "va" && !budget_given && o.weights == snvc::cli::shipped_weights(kShippedM) &&
      o.refine_weights == snvc::cli::shipped_weights(kShippedVA) && std::filesystem::exists(shipped_policy))
    policy_arg = shipped_policy;
  const std::string shipped_align = snvc::cli::shipped_weights(kShippedAlignPolicy);
  if (policy_arg.empty() && o.refine == "align" && !budget_given && !o.random_weights &&
      o.weights == snvc::cli::shipped_weights(kShippedM) && std::filesystem::exists(shipped_align))
    policy_arg = shipped_align;
  if (policy_arg != "none") o.refine_policy = policy_arg;
  if (preset_given && !o.random_weights) return usage_error("--preset goes with --random-weights (a weight file has its own config)");

  const bool tty = ::isatty(2);
  bool shown = false;
  auto progress = [&](const snvc::detect::Progress& p) {
    if (!tty) return;
    std::fprintf(stderr, "\r\033[Kframes %zu/%zu, %zu boxes, %.2f s/frame", p.frames_done, p.frames_total, p.boxes,
                 p.frames_done ? p.elapsed_s / static_cast<double>(p.frames_done) : 0.0);
    std::fflush(stderr);
    shown = true;
  };
  snvc::detect::Summary s;
  try {
    s = snvc::detect::run(o, progress);
  } catch (...) {
    if (shown) std::fprintf(stderr, "\n");
    throw;
  }
  if (shown) std::fprintf(stderr, "\n");
  std::string cascade;
  if (o.refine != "none") {
    const std::string how = s.policy.empty() ? "budget " + o.budget.str() : "policy: " + s.policy;
    const std::string kept = s.policy.empty() ? "" : ", " + std::to_string(s.policy_kept) + " kept as M's by the policy";
    const std::string hidden = "with too few visible points, " + std::to_string(s.refine_hidden) +
                               " of them hidden by other detections";
    char buf[768];
    std::snprintf(buf, sizeof buf,
                  "; %s (%s) refined %zu (%zu kept by the filter, %zu %s, %zu outside the budget%s) "
                  "in %.2f s, %.1f ms per refined proposal",
                  o.refine == "va" ? "V-A" : o.refine == "vs" ? "V-S" : "stereo alignment", how.c_str(), s.refined,
                  s.refine_filtered, s.refine_passed,
                  o.refine == "va"   ? "outside a view"
                  : o.refine == "vs" ? "outside M's volume"
                                     : hidden.c_str(),
                  s.refine_skipped, kept.c_str(),
                  s.refine_seconds,
                  s.refined + s.refine_filtered ? 1e3 * s.refine_seconds / (s.refined + s.refine_filtered) : 0.0);
    cascade = buf;
  }
  std::printf("detected %zu box%s in %zu frame%s with M (%s%s): %.2f s per frame in the network, %.2f s in all, "
              "%.1f MiB of activations, on %s%s\n",
              s.boxes, s.boxes == 1 ? "" : "es", s.frames, s.frames == 1 ? "" : "s", s.preset.c_str(),
              o.random_weights ? ", random weights" : "", s.frames ? s.network_seconds / s.frames : 0.0, s.seconds,
              s.activation_bytes / 1048576.0, s.device.c_str(), cascade.c_str());
  return 0;
}

const snvc::cli::Register kRegister{snvc::cli::Command{
    "detect", "detect 3D boxes in stereo frames with the main-scale network M (proposals for refine)", run_detect}};

}  // namespace
