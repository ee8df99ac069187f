#include "snvc/refine/pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "kitti/text.hpp"
#include "refine/dump.hpp"
#include "refine/va_input.hpp"
#include "snvc/error.hpp"
#include "snvc/geometry/roi.hpp"
#include "snvc/kitti/calib.hpp"
#include "snvc/kitti/label.hpp"
#include "snvc/model/safetensors.hpp"
#include "snvc/model/vernier_net.hpp"
#include "snvc/vk/context.hpp"
#include "snvc/kitti/split.hpp"
#include "snvc/util/file_io.hpp"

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

struct Slot {
  size_t frame = 0, line = 0;
  geometry::Box3d box;
  geometry::ViewGeometry view[2];
  cv::Mat crop[2];  // kept for --dump only
};

std::string trim_right(std::string s) {
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r' || s.back() == '\n'))
    s.pop_back();
  return s;
}

// Width and height from a PNG's IHDR chunk; false when the file is not a PNG.
bool png_size(const std::string& path, int& w, int& h) {
  std::ifstream in(path, std::ios::binary);
  unsigned char b[24];
  if (!in.read(reinterpret_cast<char*>(b), 24)) return false;
  static const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (!std::equal(sig, sig + 8, b) || std::string(reinterpret_cast<char*>(b + 12), 4) != "IHDR") return false;
  auto be = [&](int o) { return (b[o] << 24) | (b[o + 1] << 16) | (b[o + 2] << 8) | b[o + 3]; };
  w = be(16), h = be(20);
  return true;
}

void read_proposals(Frame& f, const Options& opt) {
  const auto lines = kitti::detail::read_lines(f.proposal_path);
  for (size_t i = 0; i < lines.size(); ++i) {
    Line ln;
    ln.lineno = static_cast<int>(i + 1);
    ln.raw = trim_right(lines[i]);
    ln.tokens = kitti::detail::split_ws(ln.raw);
    if (ln.tokens.empty()) continue;  // blank lines are dropped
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
    ln.out = ln.raw;
    f.lines.push_back(std::move(ln));
  }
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
    int lw, lh, rw, rh;
    if (png_size(f.left_path, lw, lh) && png_size(f.right_path, rw, rh) && (lw != rw || lh != rh))
      throw InputError(f.right_path, 0,
                       "left and right images differ in size (" + std::to_string(lw) + "x" +
                           std::to_string(lh) + " vs " + std::to_string(rw) + "x" + std::to_string(rh) + ")");
    for (const auto& ln : f.lines) candidates += ln.kind == LineKind::kNetwork;
  }
  // The output folders too, before the network build: <id>.txt, and the dump's <id>_<line>_parts.png.
  size_t longest_id = 0;
  for (const auto& f : frames) longest_id = std::max(longest_id, f.id.size());
  if (!opt.out.empty()) util::prepare_output_dir(opt.out, longest_id + 4);
  if (!opt.dump.empty()) util::prepare_output_dir(opt.dump, longest_id + 20);

  // ---- 2. the network
  if (opt.weights.empty()) throw Error("no weight file given (--weights FILE)");
  const auto weights = model::SafeTensors::read(opt.weights);
  const auto meta = weights.metadata().find("snvc_config");
  if (meta == weights.metadata().end())
    throw Error(opt.weights + ": not an snvc weight file (no \"snvc_config\" in the safetensors metadata)");
  const model::Config cfg = model::Config::from_json(meta->second, opt.weights);
  try {
    cfg.validate();
  } catch (const Error& e) {
    throw Error(opt.weights + ": " + e.what());
  }
  if (cfg.num_parts != 9)
    throw Error(opt.weights + ": the model predicts " + std::to_string(cfg.num_parts) +
                " parts; refine registers the centre and the 8 bird's-eye-view corners and needs num_parts = 9");
  vk::ContextOptions copt;
  copt.device = opt.device;
  vk::Context ctx(copt);
  sum.device = ctx.info().name;
  const int batch = static_cast<int>(std::min<size_t>(opt.batch, std::max<size_t>(1, candidates)));
  std::unique_ptr<model::VernierNet> net;
  try {
    net = std::make_unique<model::VernierNet>(ctx, cfg, weights, batch);
  } catch (const Error& e) {
    throw Error(std::string(e.what()) + " (weights " + opt.weights + " do not fit their config)");
  }

  // ---- 3. frames
  const int S = cfg.crop;
  const size_t crop_n = 3 * static_cast<size_t>(S) * S, grid_n = 2 * static_cast<size_t>(net->points());
  const size_t map_n = 9 * static_cast<size_t>(cfg.grid[1]) * cfg.grid[2];
  std::vector<float> crops[2] = {std::vector<float>(batch * crop_n, 0.0f),
                                 std::vector<float>(batch * crop_n, 0.0f)};
  std::vector<float> grids[2] = {std::vector<float>(batch * grid_n, 0.0f),
                                 std::vector<float>(batch * grid_n, 0.0f)};
  std::vector<Slot> slots;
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
  auto flush = [&] {
    if (slots.empty()) return;
    const auto tn = std::chrono::steady_clock::now();
    net->run(crops[0], crops[1], grids[0], grids[1]);
    const auto ncf = net->read("ncf");
    const auto coords = net->read("coordinates");
    sum.network_seconds += seconds_since(tn);
    for (size_t s = 0; s < slots.size(); ++s) {
      const Slot& sl = slots[s];
      Frame& f = frames[sl.frame];
      Line& ln = f.lines[sl.line];
      const auto r = refine_box(sl.box, cfg, ncf.data() + s * map_n, coords.data() + s * 18, opt.parts);
      if (r.kept) {
        // --parts center keeps ry: its token stays as it was (alpha from the input's ry).
        const bool all = opt.parts == PartsMode::kAll;
        ln.out = refined_line(ln.tokens, alpha_of(r.x, r.z, all ? r.ry : sl.box.ry), r.x, r.z, r.ry, all);
        ++sum.refined;
      } else {
        ++sum.filtered;
      }
      if (!opt.dump.empty()) {
        DumpInput d{cfg,
                    sl.box,
                    r,
                    {sl.view[0], sl.view[1]},
                    {sl.crop[0], sl.crop[1]},
                    ncf.data() + s * map_n,
                    coords.data() + s * 18,
                    {f.calib.P[2], f.calib.P[3]}};
        dump_proposal((fs::path(opt.dump) / (f.id + "_" + std::to_string(ln.lineno))).string(), d);
      }
      ++sum.network_proposals;
      ++prog.proposals_done;
      if (--f.pending == 0 && f.queued) write_frame(f);
    }
    slots.clear();
    report();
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
        Slot sl;
        sl.frame = fi, sl.line = li;
        sl.box = {ln.obj.h, ln.obj.w, ln.obj.l, ln.obj.x, ln.obj.y, ln.obj.z, ln.obj.ry};
        const size_t s = slots.size();
        const cv::Mat* const views[2] = {&rgb[0], &rgb[1]};
        float* const c[2] = {crops[0].data() + s * crop_n, crops[1].data() + s * crop_n};
        float* const gr[2] = {grids[0].data() + s * grid_n, grids[1].data() + s * grid_n};
        const std::string why =
            detail::va_input(sl.box, cfg, views, f.calib, sl.view, c, gr, opt.dump.empty() ? nullptr : sl.crop);
        if (!why.empty()) {
          say(f.proposal_path + ":" + std::to_string(ln.lineno) + ": " + ln.obj.type + " proposal " + why +
              ": copied through unchanged");
          ++sum.passed_through;
          --prog.proposals_total;
          continue;
        }
        ++f.pending;
        slots.push_back(std::move(sl));
        if (static_cast<int>(slots.size()) == batch) flush();
      }
      f.queued = true;
      if (f.pending == 0) write_frame(f);
      report();
    }
    flush();
  } catch (...) {
    for (const auto& p : written) std::remove(p.c_str());
    throw;
  }
  sum.frames = frames.size();
  sum.seconds = seconds_since(t0);
  return sum;
}

}  // namespace snvc::refine
