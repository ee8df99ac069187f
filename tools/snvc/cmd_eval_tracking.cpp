// snvc eval --tracking: multi-object tracking metrics (HOTA, CLEAR, Identity) for Car, as TrackEval computes them.
#include "eval_tracking.hpp"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "command.hpp"
#include "snvc/error.hpp"
#include "snvc/eval/tracking_eval.hpp"
#include "snvc/util/file_io.hpp"

namespace snvc::cli {

namespace {

constexpr const char* kUsage =
    R"(usage: snvc eval --tracking --gt DIR --det DIR [--seqmap FILE] [--sequences LIST] [--similarity 2d|3d]
                 [--json FILE]

Multi-object tracking metrics of KITTI tracking files for Car, computed as TrackEval (the reference code of HOTA;
its Kitti2DBox dataset) computes them: KITTI's preprocessing (Van and occluded / truncated cars are neither hits
nor misses, unmatched boxes of at most 25 px or inside DontCare regions are dropped), then HOTA, DetA, AssA, DetRe,
DetPr, AssRe, AssPr, LocA (means over the 19 thresholds 0.05..0.95), CLEAR (MOTA, MOTP, MODA, ID switches,
mostly tracked / partly / mostly lost, fragmentations) and Identity (IDF1, IDR, IDP) at similarity 0.5.

options:
  --gt DIR          the tracking ground truth: DIR/label_02/SSSS.txt and DIR/evaluate_tracking.seqmap.training
                    (TrackEval's GT_FOLDER; what snvc-synth --sequences writes as OUT/training)
  --det DIR         tracker output, DIR/SSSS.txt per sequence of the seqmap (KITTI tracking lines, 17 or 18
                    fields; a score is read but not used, as in TrackEval)
  --seqmap FILE     the sequences and their frame counts (default DIR/evaluate_tracking.seqmap.training of --gt)
  --sequences LIST  comma-separated sequence ids to evaluate (default: every sequence of the seqmap)
  --similarity S    2d: IoU of the 2D boxes (KITTI's benchmark, default); 3d: IoU of the 3D boxes (a 3D variant
                    with the same thresholds)
  --json FILE       also write the numbers as JSON
  -h, --help        this text

The table goes to standard output. Errors (a malformed line names its file and line) exit with code 1, usage errors
with 2.)";

std::string json_number(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

}  // namespace

int run_eval_tracking(const std::vector<std::string>& args) {
  if (wants_help(args)) {
    std::printf("%s\n", kUsage);
    return 0;
  }
  std::string gt, det, seqmap, seqs, sim = "2d", json;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](std::string& dst) {
      if (i + 1 >= args.size() || args[i + 1].empty()) {
        std::fprintf(stderr, "snvc eval: %s needs a value (snvc eval --tracking --help)\n", a.c_str());
        return false;
      }
      dst = args[++i];
      return true;
    };
    if (a == "--tracking") continue;
    if (a == "--gt") {
      if (!value(gt)) return 2;
    } else if (a == "--det") {
      if (!value(det)) return 2;
    } else if (a == "--seqmap") {
      if (!value(seqmap)) return 2;
    } else if (a == "--sequences") {
      if (!value(seqs)) return 2;
    } else if (a == "--similarity") {
      if (!value(sim)) return 2;
    } else if (a == "--json") {
      if (!value(json)) return 2;
    } else {
      std::fprintf(stderr, "snvc eval: unknown argument '%s' for --tracking (snvc eval --tracking --help)\n",
                   a.c_str());
      return 2;
    }
  }
  if (gt.empty() || det.empty()) {
    std::fprintf(stderr, "snvc eval: --tracking needs --gt and --det (snvc eval --tracking --help)\n");
    return 2;
  }
  if (sim != "2d" && sim != "3d") {
    std::fprintf(stderr, "snvc eval: --similarity is 2d or 3d, got '%s'\n", sim.c_str());
    return 2;
  }
  std::vector<std::string> only;
  if (!seqs.empty()) {
    only = split_commas(seqs);
    for (const auto& s : only)
      if (s.empty()) {
        std::fprintf(stderr, "snvc eval: --sequences: empty sequence id in the list\n");
        return 2;
      }
  }
  namespace fs = std::filesystem;
  if (seqmap.empty()) seqmap = (fs::path(gt) / "evaluate_tracking.seqmap.training").string();
  const auto t0 = std::chrono::steady_clock::now();
  const auto data = eval::load_tracking((fs::path(gt) / "label_02").string(), det, seqmap, only);
  const auto r = eval::evaluate_tracking(data, sim == "2d" ? eval::TrackSimilarity::kBox2d : eval::TrackSimilarity::kBox3d);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  long frames = 0;
  for (const auto& s : data) frames += s.frames;
  std::printf("Car tracking, %zu sequence%s, %ld frames, %s box IoU; %ld ground-truth boxes in %ld tracks, %ld tracker "
              "boxes in %ld tracks (after KITTI's preprocessing)\n\n",
              data.size(), data.size() == 1 ? "" : "s", frames, sim == "2d" ? "2D" : "3D", r.gt_dets, r.gt_tracks,
              r.tracker_dets, r.tracker_tracks);
  std::printf("  HOTA   DetA   AssA  DetRe  DetPr  AssRe  AssPr   LocA\n");
  std::printf("%6.2f %6.2f %6.2f %6.2f %6.2f %6.2f %6.2f %6.2f\n\n", 100 * r.hota, 100 * r.deta, 100 * r.assa,
              100 * r.detre, 100 * r.detpr, 100 * r.assre, 100 * r.asspr, 100 * r.loca);
  std::printf("  MOTA   MOTP   MODA  IDF1   IDR    IDP   IDSW   MT   PT   ML  Frag     TP     FN     FP\n");
  std::printf("%6.2f %6.2f %6.2f %5.2f %5.2f %6.2f %5ld %4ld %4ld %4ld %5ld %6ld %6ld %6ld\n", 100 * r.mota,
              100 * r.motp, 100 * r.moda, 100 * r.idf1, 100 * r.idr, 100 * r.idp, r.idsw, r.mt, r.pt, r.ml, r.frag,
              r.clr_tp, r.clr_fn, r.clr_fp);
  if (!json.empty()) {
    std::string j = "{\n  \"format\": \"snvc-tracking-eval\",\n  \"class\": \"Car\",\n  \"similarity\": \"" + sim +
                    "\",\n  \"sequences\": " + std::to_string(data.size()) + ",\n";
    auto put = [&](const char* k, double v, bool last = false) {
      j += std::string("  \"") + k + "\": " + json_number(v) + (last ? "\n" : ",\n");
    };
    put("HOTA", r.hota), put("DetA", r.deta), put("AssA", r.assa), put("DetRe", r.detre), put("DetPr", r.detpr);
    put("AssRe", r.assre), put("AssPr", r.asspr), put("LocA", r.loca), put("MOTA", r.mota), put("MOTP", r.motp);
    put("MODA", r.moda), put("CLR_Re", r.clr_recall), put("CLR_Pr", r.clr_precision), put("IDF1", r.idf1);
    put("IDR", r.idr), put("IDP", r.idp), put("IDSW", static_cast<double>(r.idsw)), put("MT", static_cast<double>(r.mt));
    put("PT", static_cast<double>(r.pt)), put("ML", static_cast<double>(r.ml)), put("Frag", static_cast<double>(r.frag));
    put("CLR_TP", static_cast<double>(r.clr_tp)), put("CLR_FN", static_cast<double>(r.clr_fn));
    put("CLR_FP", static_cast<double>(r.clr_fp)), put("IDTP", static_cast<double>(r.idtp));
    put("IDFN", static_cast<double>(r.idfn)), put("IDFP", static_cast<double>(r.idfp), true);
    j += "}\n";
    util::write_atomically(json, j);
    std::printf("\nwrote %s\n", json.c_str());
  }
  std::fprintf(stderr, "time: %.0f ms\n", ms);
  return 0;
}

}  // namespace snvc::cli
