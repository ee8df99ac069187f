// snvc refine: KITTI-layout stereo frames + proposals in KITTI label format in, refined KITTI labels out.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "command.hpp"
#include "shipped_files.hpp"
#include "snvc/error.hpp"
#include "folders/refine_pipeline.hpp"

namespace {

constexpr const char* kUsage =
    R"(usage: snvc refine --data DIR --proposals DIR --out DIR [--weights FILE] [--split FILE] [--classes Car,Van]
                   [--min-score S] [--max-proposals-per-batch N] [--device D] [--parts all|center] [--dump DIR]

Refines 3D car proposals with the SNVC Vernier-scale network V-A: per proposal, crops of the left and right
image around its region of interest, the network's 9 part maps and part coordinates, and a confidence-weighted
rigid registration of the proposal's parts to the predicted ones. x, z and rotation_y are refined and alpha is
recomputed; every other field is copied from the input text unchanged.

options:
  --data DIR        KITTI split folder with image_2/ (left), image_3/ (right) and calib/ (P2, P3 are used)
  --proposals DIR   proposal files <id>.txt, KITTI label lines with 15 or 16 fields (score last)
  --out DIR         output folder (created when missing): one <id>.txt per frame, lines in input order
  --weights FILE    snvc weight file (.safetensors; the model config is read from its metadata). Default:
                    SNVC_WEIGHTS, else the shipped weights/snvc-va-tiny-synthetic.safetensors, a model
                    trained on synthetic scenes only: real KITTI images need weights trained on KITTI
                    (tools/convert_official.py converts the official release)
  --split FILE      process only the frame ids listed in FILE (one per line); a listed frame without a
                    proposal file gets an empty output file. Default: every <id>.txt in --proposals.
  --classes LIST    comma-separated types to refine (default Car,Van); other lines are copied through
  --min-score S     copy proposals whose score is below S through unrefined (lines without a score are refined)
  --max-proposals-per-batch N
                    proposals per network run, across frames (default 4)
  --device D        Vulkan device: an index from `snvc devices` or a substring of its name (default:
                    SNVC_DEVICE, else the first GPU, else lavapipe)
  --parts all|center  all: register all 9 parts (default); center: the paper's centre-only ablation
                    (the centre moves to the predicted centre part, rotation_y is kept)
  --dump DIR        write, per proposal, <id>_<line>_left.png / _right.png (the crops with the projected RoI in
                    green, the proposal in yellow, the refined box in red) and <id>_<line>_parts.png (the 9 part
                    maps with the predicted part positions)
  -h, --help        this text

Proposals behind either camera or not overlapping either image, and proposals whose part maps fail the
filter (a raw value outside [-1, 2]), are copied through unchanged (the first two with a warning on
standard error). Output files are written under a temporary name and renamed; on any error the files this
run wrote are removed. Progress goes to standard error when it is a terminal; a one-line summary goes to
standard output. Exit codes: 0 success, 2 usage error, 1 any other error (the message names the file and
line, or the tensor).

The shipped files named above are looked up in SNVC_WEIGHTS_DIR when it is set, else in share/snvc/weights/ of an
installed snvc (cmake --install), else in weights/ of the source tree this program was built from.)";

using snvc::cli::parse_double;

int usage_error(const std::string& m) { return snvc::cli::usage_error("refine", m); }

std::string eta_text(double s) {
  char buf[32];
  if (!std::isfinite(s) || s < 0) return "--";
  if (s >= 3600)
    std::snprintf(buf, sizeof buf, "%dh%02dm", static_cast<int>(s / 3600), static_cast<int>(s / 60) % 60);
  else
    std::snprintf(buf, sizeof buf, "%dm%02ds", static_cast<int>(s / 60), static_cast<int>(s) % 60);
  return buf;
}

int run_refine(const std::vector<std::string>& args) {
  if (snvc::cli::wants_help(args)) {
    std::printf("%s\n", kUsage);
    return 0;
  }
  snvc::refine::Options o;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    std::string v;
    const bool has_value = i + 1 < args.size() && !args[i + 1].empty();
    auto need = [&]() {
      if (!has_value) return false;
      v = args[++i];
      return true;
    };
    if (a == "--data" || a == "--proposals" || a == "--out" || a == "--weights" || a == "--split" ||
        a == "--classes" || a == "--min-score" || a == "--max-proposals-per-batch" || a == "--device" ||
        a == "--parts" || a == "--dump") {
      if (!need()) return usage_error(a + " needs a value");
    } else {
      return usage_error("unknown argument '" + a + "'");
    }
    if (a == "--data")
      o.data = v;
    else if (a == "--proposals")
      o.proposals = v;
    else if (a == "--out")
      o.out = v;
    else if (a == "--weights")
      o.weights = v;
    else if (a == "--split")
      o.split = v;
    else if (a == "--device")
      o.device = v;
    else if (a == "--dump")
      o.dump = v;
    else if (a == "--classes") {
      o.classes = snvc::cli::split_commas(v);
      for (const auto& c : o.classes)
        if (c.empty()) return usage_error("--classes: empty class name in '" + v + "'");
    } else if (a == "--min-score") {
      double s;
      if (!parse_double(v, s)) return usage_error("--min-score: '" + v + "' is not a number");
      o.min_score = s;
    } else if (a == "--max-proposals-per-batch") {
      double n;
      if (!parse_double(v, n) || n < 1 || n != std::floor(n) || n > 4096)
        return usage_error("--max-proposals-per-batch: '" + v + "' is not an integer in 1..4096");
      o.batch = static_cast<int>(n);
    } else if (a == "--parts") {
      if (v == "all")
        o.parts = snvc::refine::PartsMode::kAll;
      else if (v == "center")
        o.parts = snvc::refine::PartsMode::kCenter;
      else
        return usage_error("--parts: '" + v + "' is neither all nor center");
    }
  }
  if (o.data.empty() || o.proposals.empty() || o.out.empty())
    return usage_error("--data, --proposals and --out are required");
  if (!snvc::cli::default_weights(o.weights, "SNVC_WEIGHTS", "snvc-va-tiny-synthetic.safetensors", "refine",
                                  "--weights"))
    return 2;
  {
    std::error_code e1, e2;
    const auto po = std::filesystem::weakly_canonical(o.out, e1),
               pp = std::filesystem::weakly_canonical(o.proposals, e2);
    if (!e1 && !e2 && po == pp) return usage_error("--out must not be the --proposals folder");
  }

  const bool tty = ::isatty(2);
  bool progress_shown = false;
  auto progress = [&](const snvc::refine::Progress& p) {
    if (!tty) return;
    const double rate = p.elapsed_s > 0 ? p.proposals_done / p.elapsed_s : 0;
    const double eta = rate > 0 ? (p.proposals_total - p.proposals_done) / rate : NAN;
    std::fprintf(stderr, "\r\033[Kframes %zu/%zu, proposals %zu/%zu, %.2f proposals/s, ETA %s", p.frames_done,
                 p.frames_total, p.proposals_done, p.proposals_total, rate, eta_text(eta).c_str());
    std::fflush(stderr);
    progress_shown = true;
  };
  auto warn = [&](const std::string& m) {
    if (progress_shown) std::fprintf(stderr, "\r\033[K");
    std::fprintf(stderr, "snvc refine: warning: %s\n", m.c_str());
  };
  snvc::refine::Summary s;
  try {
    s = snvc::refine::run(o, progress, warn);
  } catch (...) {
    if (progress_shown) std::fprintf(stderr, "\n");
    throw;
  }
  if (progress_shown) std::fprintf(stderr, "\n");
  const double per = s.network_proposals ? s.seconds / s.network_proposals : 0;
  std::printf(
      "refined %zu frame%s: %zu proposals refined, %zu passed through (%zu failed the filter, "
      "%zu behind a camera or outside an image), %zu skipped (class or score); "
      "%.1f ms per proposal (%.2f s in all, %.2f s in the network, on %s)\n",
      s.frames, s.frames == 1 ? "" : "s", s.refined, s.filtered + s.passed_through, s.filtered,
      s.passed_through, s.skipped, per * 1e3, s.seconds, s.network_seconds, s.device.c_str());
  return 0;
}

const snvc::cli::Register kRegister{snvc::cli::Command{
    "refine", "refine 3D car proposals (KITTI labels) with the Vernier-scale network", run_refine}};

}  // namespace
