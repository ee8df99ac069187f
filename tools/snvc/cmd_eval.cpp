// snvc eval: the official KITTI object metrics (AP 2D / AOS / BEV / 3D at R11 and R40) of detection labels.
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "command.hpp"
#include "eval_tracking.hpp"
#include "snvc/error.hpp"
#include "snvc/eval/kitti_eval.hpp"
#include "snvc/eval/report.hpp"

namespace {

constexpr const char* kUsage =
    R"(usage: snvc eval --gt DIR --det DIR [--split FILE] [--classes LIST] [--json FILE] [--plots DIR]

Evaluates KITTI object detection labels exactly as the official KITTI devkit does (evaluate_object.cpp and
its 3D offline variant): average precision of 2D boxes, AOS, bird's-eye-view and 3D boxes, for the easy,
moderate and hard difficulties, with both recall conventions (R11: 11 points from recall 0; R40: 40 points,
recall 0 skipped). A match needs overlap > 0.7 for Car and > 0.5 for Pedestrian and Cyclist.

options:
  --gt DIR        ground truth label folder (KITTI label_2 layout: <id>.txt, 15 fields per line)
  --det DIR       detection folder (<id>.txt, 16 fields per line: the label fields and a score).
                  A frame without a detection file has no detections; a detection file whose id has
                  no ground truth file is an error.
  --split FILE    evaluate only the frame ids listed in FILE (one per line, e.g. ImageSets/val.txt);
                  default: every <id>.txt in the ground truth folder
  --classes LIST  comma-separated classes among Car, Pedestrian, Cyclist (default: all three). As in the
                  devkit, a class is evaluated for a metric only when some detection of it has that
                  metric's data (see the table's notes).
  --json FILE     also write the results (APs, 41-point curves, score thresholds) as JSON
  --plots DIR     also write precision-recall curves, <class>_<kind>.png with kind detection (2D),
                  orientation (AOS), detection_ground (BEV) or detection_3d (3D), class in lower case,
                  and the devkit's plot data beside them (.txt: recall i/40, easy, moderate, hard)
  -h, --help      this text

snvc eval --tracking --gt DIR --det DIR ... evaluates KITTI tracking files instead (HOTA, MOTA, IDF1; see
snvc eval --tracking --help).

The table goes to standard output, the time taken to standard error. Errors (a malformed line names its
file and line) go to standard error with exit code 1; a usage error exits with 2.)";

int run_eval(const std::vector<std::string>& args) {
  for (const auto& a : args)
    if (a == "--tracking") return snvc::cli::run_eval_tracking(args);
  if (snvc::cli::wants_help(args)) {
    std::printf("%s\n", kUsage);
    return 0;
  }
  std::string gt, det, split, json, plots;
  std::vector<std::string> classes = {"Car", "Pedestrian", "Cyclist"};
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](std::string& dst) {
      if (i + 1 >= args.size() || args[i + 1].empty()) {
        std::fprintf(stderr, "snvc eval: %s needs a value (snvc eval --help)\n", a.c_str());
        return false;
      }
      dst = args[++i];
      return true;
    };
    std::string cls;
    if (a == "--gt") {
      if (!value(gt)) return 2;
    } else if (a == "--det") {
      if (!value(det)) return 2;
    } else if (a == "--split") {
      if (!value(split)) return 2;
    } else if (a == "--json") {
      if (!value(json)) return 2;
    } else if (a == "--plots") {
      if (!value(plots)) return 2;
    } else if (a == "--classes") {
      if (!value(cls)) return 2;
      classes = snvc::cli::split_commas(cls);
    } else {
      std::fprintf(stderr, "snvc eval: unknown argument '%s' (snvc eval --help)\n", a.c_str());
      return 2;
    }
  }
  if (gt.empty() || det.empty()) {
    std::fprintf(stderr, "snvc eval: --gt and --det are required (snvc eval --help)\n");
    return 2;
  }
  std::vector<std::string> names;
  for (const auto& c : classes) {
    if (c.empty()) {
      std::fprintf(stderr, "snvc eval: --classes: empty class name in the list\n");
      return 2;
    }
    names.push_back(snvc::eval::class_spec(c).name);  // throws for unknown classes
  }

  const auto t0 = std::chrono::steady_clock::now();
  const auto frames = snvc::eval::load_frames(gt, det, split);
  const auto t1 = std::chrono::steady_clock::now();
  const auto result = snvc::eval::evaluate(frames, names);
  const auto t2 = std::chrono::steady_clock::now();

  std::fputs(snvc::eval::format_table(result).c_str(), stdout);
  if (!json.empty()) {
    snvc::eval::write_json(result, json, gt, det, split);
    std::printf("\nwrote %s\n", json.c_str());
  }
  if (!plots.empty()) {
    const auto files = snvc::eval::write_plots(result, plots);
    std::printf("wrote %zu plot files to %s\n", files.size(), plots.c_str());
  }
  const auto ms = [](auto a, auto b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
  std::fprintf(stderr, "time: loading %.0f ms, evaluation %.0f ms\n", ms(t0, t1), ms(t1, t2));
  return 0;
}

const snvc::cli::Register kRegister{snvc::cli::Command{
    "eval", "official KITTI object metrics (AP 2D/AOS/BEV/3D, R11 and R40) of detection labels", run_eval}};

}  // namespace
