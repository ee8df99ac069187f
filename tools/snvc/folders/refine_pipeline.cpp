#include "folders/refine_pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "kitti/text.hpp"
#include "folders/refine_dump.hpp"
#include "snvc/error.hpp"
#include "snvc/geometry/roi.hpp"
#include "snvc/kitti/calib.hpp"
#include "snvc/kitti/label.hpp"
#include "snvc/model/weight_file.hpp"
#include "snvc/refine/box_refiner.hpp"
#include "snvc/vk/context.hpp"
#include "snvc/kitti/split.hpp"
#include "snvc/util/file_io.hpp"
#include "snvc/util/image_io.hpp"

namespace fs = std::filesystem;

namespace snvc::refine {

std::string refined_line(const std::vector<std::string>& tokens, double alpha, double x, double z, double ry,
                         bool new_ry) {
  auto f6 = [](double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.6f", v);
    return std::string(buf);
  };
  std::string s;
  for (size_t i = 0; i < tokens.size(); ++i) {
    if (i) s += ' ';
    if (i == 3)
      s += f6(alpha);
    else if (i == 11)
      s += f6(x);
    else if (i == 13)
      s += f6(z);
    else if (i == 14 && new_ry)
      s += f6(ry);
    else
      s += tokens[i];
  }
  return s;
}

namespace {

enum class LineKind { kCopy, kNetwork };

struct Line {
  int lineno = 0;
  std::string raw;  // the input line without trailing whitespace / CR
  std::vector<std::string> tokens;
  kitti::Object obj;
  LineKind kind = LineKind::kCopy;
  std::string out;
};

struct Frame {
  std::string id, proposal_path, left_path, right_path, calib_path;
  bool has_proposals = false;
  kitti::Calib calib;
  std::vector<Line> lines;
  size_t pending = 0;   // lines waiting for a network result
  bool queued = false;  // every line handled or in a batch
  bool written = false;
};

std::string trim_right(std::string s) {
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r' || s.back() == '\n'))
    s.pop_back();
  return s;
}

void read_proposals(Frame& f, const Options& opt) {
  const auto lines = kitti::detail::read_lines(f.proposal_path);
  kitti::detail::Problems problems(f.proposal_path);  // every bad line of the file in one error
  for (size_t i = 0; i < lines.size(); ++i) {
    Line ln;
    ln.lineno = static_cast<int>(i + 1);
    ln.raw = trim_right(lines[i]);
    ln.tokens = kitti::detail::split_ws(ln.raw);
    if (ln.tokens.empty()) continue;  // blank lines are dropped
    const bool ok = problems.check([&] {
      ln.obj = kitti::parse_label_line(ln.raw, f.proposal_path, ln.lineno);
      const bool selected = std::find(opt.classes.begin(), opt.classes.end(), ln.obj.type) != opt.classes.end();
      const bool low = opt.min_score && ln.obj.score && *ln.obj.score < *opt.min_score;
      if (selected) {
        // Only refined lines need a real box (DontCare lines carry -1 dimensions).
        const char* names[3] = {"height", "width", "length"};
        const double dims[3] = {ln.obj.h, ln.obj.w, ln.obj.l};
        for (int d = 0; d < 3; ++d)
          if (!(dims[d] > 0))
            throw InputError(f.proposal_path, ln.lineno,
                             std::string(names[d]) + " must be positive, found " + ln.tokens[8 + d]);
      }
      ln.kind = selected && !low ? LineKind::kNetwork : LineKind::kCopy;
    });
    if (!ok) continue;
    ln.out = ln.raw;
    f.lines.push_back(std::move(ln));
  }
  problems.finish();
}

}  // namespace

Summary run(const Options& opt, const ProgressFn& progress, const WarnFn& warn) {
  const auto t0 = std::chrono::steady_clock::now();
  auto seconds_since = [](auto t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  };
  auto say = [&](const std::string& m) {
    if (warn) warn(m);
  };
  Summary sum;

  // ---- 1. inputs
  for (const char* sub : {"image_2", "image_3", "calib"})
    if (!fs::is_directory(fs::path(opt.data) / sub))
      throw InputError(
          (fs::path(opt.data) / sub).string(), 0,
          "folder not found (--data is a KITTI split folder with image_2/, image_3/ and calib/)");
  if (!fs::is_directory(opt.proposals)) throw InputError(opt.proposals, 0, "proposal folder not found");
  if (opt.batch < 1) throw Error("--max-proposals-per-batch must be at least 1");
  std::vector<std::string> ids;
  if (!opt.split.empty()) {
    ids = kitti::read_split_file(opt.split);
  } else {
    for (const auto& e : fs::directory_iterator(opt.proposals))
      if (e.is_regular_file() && e.path().extension() == ".txt") ids.push_back(e.path().stem().string());
    std::sort(ids.begin(), ids.end());
    if (ids.empty()) throw InputError(opt.proposals, 0, "no proposal files (<id>.txt) in the folder");
  }
  std::vector<Frame> frames(ids.size());
  size_t candidates = 0;
  for (size_t i = 0; i < ids.size(); ++i) {
    Frame& f = frames[i];
    f.id = ids[i];
    f.proposal_path = (fs::path(opt.proposals) / (f.id + ".txt")).string();
    f.left_path = (fs::path(opt.data) / "image_2" / (f.id + ".png")).string();
    f.right_path = (fs::path(opt.data) / "image_3" / (f.id + ".png")).string();
    f.calib_path = (fs::path(opt.data) / "calib" / (f.id + ".txt")).string();
    f.has_proposals = fs::exists(f.proposal_path);
    if (f.has_proposals) read_proposals(f, opt);  // a split frame without a file has no proposals
    bool needs_images = false;
    for (const auto& ln : f.lines) needs_images |= ln.kind == LineKind::kNetwork;
    if (!needs_images) continue;
    for (const auto& p : {f.left_path, f.right_path})
      if (!fs::is_regular_file(p)) throw InputError(p, 0, "image not found (frame " + f.id + ")");
    if (!fs::is_regular_file(f.calib_path))
      throw InputError(f.calib_path, 0, "calibration not found (frame " + f.id + ")");
    f.calib = kitti::read_calib_file(f.calib_path);
    util::check_image_pair(f.left_path, f.right_path);
    // Each image decoded once here too (~15 ms for a KITTI PNG, against ~1 s per proposal), so that a broken file
    // is reported before the network build rather than after hours of other frames.
    for (const auto& p : {f.left_path, f.right_path}) util::read_bgr(p);
    for (const auto& ln : f.lines) candidates += ln.kind == LineKind::kNetwork;
  }
  // The output folders too, before the network build: <id>.txt, and the dump's <id>_<line>_parts.png.
  size_t longest_id = 0;
  for (const auto& f : frames) longest_id = std::max(longest_id, f.id.size());
  if (!opt.out.empty()) util::prepare_output_dir(opt.out, longest_id + 4);
  if (!opt.dump.empty()) util::prepare_output_dir(opt.dump, longest_id + 20);

  // ---- 2. the network
  if (opt.weights.empty()) throw Error("no weight file given (--weights FILE)");
  const model::WeightFile weights = model::open_weights(opt.weights);
  model::require_kind(weights, model::WeightKind::kVernierA, "snvc refine --weights");
  vk::ContextOptions copt;
  copt.device = opt.device;
  vk::Context ctx(copt);
  sum.device = ctx.info().name;
  const int batch = static_cast<int>(std::min<size_t>(opt.batch, std::max<size_t>(1, candidates)));
  BoxRefiner refiner(ctx, weights, batch, nullptr, opt.parts);
  const model::Config& cfg = refiner.config();

  // ---- 3. frames: proposals stream into the refiner, batches fill across frames
  std::vector<std::string> written;
  Progress prog;
  prog.frames_total = frames.size();
  prog.proposals_total = candidates;

  auto write_frame = [&](Frame& f) {
    std::string text;
    for (const auto& ln : f.lines) text += ln.out + "\n";
    const std::string path = (fs::path(opt.out) / (f.id + ".txt")).string();
    util::write_atomically(path, text);
    written.push_back(path);
    f.written = true;
    ++prog.frames_done;
  };
  auto report = [&] {
    prog.elapsed_s = seconds_since(t0);
    if (progress) progress(prog);
  };
  // One proposal's network result: its output line, the dump, and the frame's file once all its lines are done.
  auto done = [&](size_t fi, size_t li, const geometry::Box3d& box) {
    return [&, fi, li, box](const BoxRefiner::Result& r, const BoxRefiner::Trace& tr) {
      Frame& f = frames[fi];
      Line& ln = f.lines[li];
      if (r.kind == BoxRefiner::Result::Kind::kRefined) {
        // --parts center keeps ry: its token stays as it was (alpha from the input's ry).
        const bool all = opt.parts == PartsMode::kAll;
        ln.out = refined_line(ln.tokens, alpha_of(r.x, r.z, r.ry), r.x, r.z, r.ry, all);
        ++sum.refined;
      } else {
        ++sum.filtered;
      }
      if (!opt.dump.empty()) {
        DumpInput d{cfg, box, r.detail, {tr.view[0], tr.view[1]}, {tr.crop[0], tr.crop[1]}, tr.ncf, tr.coords,
                    {f.calib.P[2], f.calib.P[3]}};
        dump_proposal((fs::path(opt.dump) / (f.id + "_" + std::to_string(ln.lineno))).string(), d);
      }
      ++sum.network_proposals;
      ++prog.proposals_done;
      if (--f.pending == 0 && f.queued) write_frame(f);
      if (prog.proposals_done % static_cast<size_t>(batch) == 0) report();
    };
  };

  try {
    for (size_t fi = 0; fi < frames.size(); ++fi) {
      Frame& f = frames[fi];
      cv::Mat rgb[2];
      for (size_t li = 0; li < f.lines.size(); ++li) {
        Line& ln = f.lines[li];
        if (ln.kind != LineKind::kNetwork) {
          ++sum.skipped;
          continue;
        }
        if (rgb[0].empty()) {
          rgb[0] = util::read_rgb(f.left_path), rgb[1] = util::read_rgb(f.right_path);
          if (rgb[0].size() != rgb[1].size())
            throw InputError(f.right_path, 0, "left and right images differ in size");
        }
        const geometry::Box3d box = geometry::box_of(ln.obj);
        const cv::Mat* const views[2] = {&rgb[0], &rgb[1]};
        ++f.pending;  // before submit: a full batch runs inside it
        const std::string why = refiner.submit(views, f.calib, box, done(fi, li, box), !opt.dump.empty());
        if (!why.empty()) {
          --f.pending;
          say(f.proposal_path + ":" + std::to_string(ln.lineno) + ": " + ln.obj.type + " proposal " + why +
              ": copied through unchanged");
          ++sum.passed_through;
          --prog.proposals_total;
        }
      }
      f.queued = true;
      if (f.pending == 0) write_frame(f);
      report();
    }
    refiner.flush();
    report();
  } catch (...) {
    for (const auto& p : written) std::remove(p.c_str());
    throw;
  }
  sum.network_seconds = refiner.network_seconds();
  sum.frames = frames.size();
  sum.seconds = seconds_since(t0);
  return sum;
}

}  // namespace snvc::refine
