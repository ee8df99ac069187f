#include "folders/track_pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>

#include "snvc/error.hpp"
#include "snvc/kitti/calib.hpp"
#include "snvc/kitti/label.hpp"
#include "snvc/kitti/tracking.hpp"
#include "snvc/geometry/roi.hpp"
#include "snvc/model/weight_file.hpp"
#include "snvc/refine/stereo_align.hpp"
#include "snvc/snvc.hpp"
#include "snvc/util/file_io.hpp"
#include "snvc/util/image_io.hpp"
#include "snvc/vk/context.hpp"

#include <opencv2/imgproc.hpp>

namespace snvc::track {

namespace fs = std::filesystem;

namespace {

struct Sequence {
  std::string name;
  int frames = 0;
  kitti::Calib calib;
  int width = 0, height = 0;
  // With --detections: each frame's boxes, read and checked once before any work; empty where there is no file
  // (only regular key frames must have one).
  std::vector<std::optional<std::vector<kitti::Object>>> detections;
};

std::string frame_name(int f) {
  char b[16];
  std::snprintf(b, sizeof b, "%06d", f);
  return b;
}

// The frames of image_02/<seq>/: NNNNNN.png named 000000, 000001, ... without a gap.
int count_frames(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && e.path().extension() == ".png") names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  if (names.empty()) throw InputError(dir.string(), 0, "no NNNNNN.png frames");
  for (size_t i = 0; i < names.size(); ++i)
    if (names[i] != frame_name(static_cast<int>(i)))
      throw InputError(dir.string(), 0,
                       "frames must be named 000000.png, 000001.png, ... without a gap; frame " +
                           frame_name(static_cast<int>(i)) + ".png is missing (found " + names[i] + ".png)");
  return static_cast<int>(names.size());
}

}  // namespace

Summary run(const Options& opt, const std::function<void(const Progress&)>& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  const fs::path root(opt.data);
  Summary sum;
  // ---- 1. inputs
  for (const char* sub : {"image_02", "image_03", "calib"})
    if (!fs::is_directory(root / sub))
      throw InputError((root / sub).string(), 0,
                       "folder not found (--data is a KITTI tracking split folder with image_02/, image_03/, calib/)");
  if (opt.key_every < 1) throw Error("--key-every must be at least 1");
  if (opt.refine != "va" && opt.refine != "align" && opt.refine != "none")
    throw Error("--refine '" + opt.refine + "' is not va, align or none");
  if (opt.max_frames && *opt.max_frames < 1) throw Error("--max-frames must be at least 1");
  std::vector<std::string> names = opt.sequences;
  if (names.empty()) {
    for (const auto& e : fs::directory_iterator(root / "image_02"))
      if (e.is_directory()) names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    if (names.empty()) throw InputError((root / "image_02").string(), 0, "no sequence folders");
  }
  std::vector<Sequence> seqs;
  for (const auto& name : names) {
    Sequence s;
    s.name = name;
    const fs::path ld = root / "image_02" / name, rd = root / "image_03" / name;
    if (!fs::is_directory(ld)) throw InputError(ld.string(), 0, "sequence " + name + " not found");
    s.frames = count_frames(ld);
    if (opt.max_frames) s.frames = std::min(s.frames, *opt.max_frames);
    const fs::path c = root / "calib" / (name + ".txt");
    if (!fs::is_regular_file(c)) throw InputError(c.string(), 0, "calibration not found (sequence " + name + ")");
    s.calib = kitti::read_calib_file(c.string());
    for (int f = 0; f < s.frames; ++f) {
      const std::string l = (ld / (frame_name(f) + ".png")).string(), r = (rd / (frame_name(f) + ".png")).string();
      if (!fs::is_regular_file(r)) throw InputError(r, 0, "right image not found (sequence " + name + ")");
      util::check_image_pair(l, r);
      // Each image decoded once here (~15 ms for a KITTI PNG, against seconds of M per frame): a broken file is
      // reported before the network build rather than after hours of other frames.
      const cv::Mat left = util::read_bgr(l);
      util::read_bgr(r);
      if (f == 0) s.width = left.cols, s.height = left.rows;
      if (left.cols != s.width || left.rows != s.height)
        throw InputError(l, 0, "image size differs from the sequence's first frame");
    }
    if (!opt.detections.empty()) {
      s.detections.resize(s.frames);
      for (int f = 0; f < s.frames; ++f) {
        // Only the regular key frames must have a file: a frame the tracker asks for on top uses one when present.
        const fs::path d = fs::path(opt.detections) / name / (frame_name(f) + ".txt");
        if (!fs::is_regular_file(d)) {
          if (f % opt.key_every == 0) throw InputError(d.string(), 0, "detections of a key frame not found");
          continue;
        }
        s.detections[f] = kitti::read_label_file(d.string());
        for (const auto& o : *s.detections[f])
          if (!o.score) throw InputError(d.string(), 0, "a detection without a score");
      }
    }
    seqs.push_back(std::move(s));
  }
  size_t longest = 0;
  for (const auto& s : seqs) longest = std::max(longest, s.name.size() + 4);
  util::prepare_output_dir(opt.out, longest);
  if (!opt.detections_out.empty())
    for (const auto& s : seqs) util::prepare_output_dir((fs::path(opt.detections_out) / s.name).string(), 10);

  // ---- 2. the networks
  std::unique_ptr<Detector> det;
  std::unique_ptr<Refiner> ref;
  std::unique_ptr<vk::Context> align_ctx;  // the stereo alignment's own device context (Detector keeps its own)
  std::unique_ptr<refine::StereoAligner> aligner;
  if (opt.refine == "va") {
    if (opt.refine_weights.empty()) throw Error("--refine va needs V-A weights (--refine-weights FILE)");
    model::require_kind(model::open_weights(opt.refine_weights), model::WeightKind::kVernierA, "--refine va");
  }
  if (opt.detections.empty()) {
    if (opt.weights.empty()) throw Error("no M weight file given (--weights FILE)");
    model::require_kind(model::open_weights(opt.weights), model::WeightKind::kMain, "snvc track --weights");
    DetectorOptions dopt;
    dopt.device = opt.device;
    det = std::make_unique<Detector>(opt.weights, dopt);
    sum.device = det->device();
  }
  if (opt.refine == "va") {
    RefinerOptions ropt;
    ropt.device = opt.device;
    ropt.batch = opt.refine_batch;
    ref = std::make_unique<Refiner>(opt.refine_weights, ropt);
    sum.device = ref->device();
  }
  if (opt.refine == "align") {
    vk::ContextOptions co;
    co.device = opt.device;
    align_ctx = std::make_unique<vk::Context>(co);
    aligner = std::make_unique<refine::StereoAligner>(*align_ctx);
    sum.device = align_ctx->info().name;
  }

  // ---- the tracker's options with the defaults that depend on V
  TrackerOptions tracker_opt = opt.tracker;
  const std::optional<double> depth_noise =
      opt.refine_depth_noise ? opt.refine_depth_noise : opt.refine == "align" ? std::optional<double>(0.3) : std::nullopt;
  if (depth_noise) {
    tracker_opt.refiner.along0 = tracker_opt.detector.along0 * *depth_noise;
    tracker_opt.refiner.along2 = tracker_opt.detector.along2 * *depth_noise;
  }
  if (opt.birth_score)
    tracker_opt.birth_score = *opt.birth_score;
  else if (opt.refine == "align" && opt.key_every > 1)
    tracker_opt.birth_score = 0.35;

  // ---- 3. sequences
  std::vector<std::string> written;
  std::vector<int> track_ids;
  Progress prog;
  prog.sequences_total = seqs.size();
  try {
    for (const auto& s : seqs) {
      Tracker tracker(tracker_opt, s.calib.P[2], s.width, s.height);
      std::vector<kitti::TrackedObject> rows;
      const fs::path ld = root / "image_02" / s.name, rd = root / "image_03" / s.name;
      prog.sequence = s.name, prog.frames = s.frames;
      int max_id = -1;
      cv::Mat prev_grey;                          // the previous frame's left image, grey (temporal alignment)
      std::map<int, geometry::Box3d> prev_boxes;  // each track's box at the end of the previous frame
      for (int f = 0; f < s.frames; ++f) {
        const bool asked = tracker.wants_detector();
        tracker.next_frame();
        const std::string lp = (ld / (frame_name(f) + ".png")).string();
        bool key = f % opt.key_every == 0 || asked;
        if (key && !det && !s.detections[f]) key = false;  // asked, but no file
        cv::Mat left, right, left_grey;
        const bool temporal = aligner && opt.temporal;
        if ((key && det) || (!key && (ref || aligner))) {
          left = util::read_bgr(lp);
          right = util::read_bgr((rd / (frame_name(f) + ".png")).string());
        } else if (temporal) {
          left = util::read_bgr(lp);  // the next frame's previous image
        }
        if (temporal) cv::cvtColor(left, left_grey, cv::COLOR_BGR2GRAY);
        if (key) {
          std::vector<kitti::Object> boxes;
          if (det) {
            try {
              boxes = det->detect(left, right, s.calib);
            } catch (const Error& e) {
              throw Error(lp + ": " + e.what());
            }
            if (!opt.detections_out.empty()) {
              const std::string p = (fs::path(opt.detections_out) / s.name / (frame_name(f) + ".txt")).string();
              kitti::write_label_file(p, boxes);
              written.push_back(p);
            }
          } else {
            boxes = *s.detections[f];
          }
          tracker.add_detections(boxes);
          ++sum.detector_runs;
        } else if (ref) {
          const std::vector<kitti::Object> props = tracker.predicted_boxes(&track_ids, opt.refine_above);
          if (!props.empty()) {
            std::vector<RefinedBox> res;
            try {
              res = ref->refine(left, right, s.calib, props);
            } catch (const Error& e) {
              throw Error(lp + ": " + e.what());
            }
            std::vector<std::optional<kitti::Object>> meas(res.size());
            for (size_t i = 0; i < res.size(); ++i) {
              const bool ok = res[i].status == RefinedBox::Status::kRefined && !res[i].part_confidence.empty() &&
                              res[i].part_confidence[0] >= opt.min_confidence;
              if (ok) meas[i] = res[i].box;
              ok ? ++sum.refined : ++sum.refine_failed;
            }
            tracker.add_refined(track_ids, meas);
          }
        } else if (aligner) {
          const std::vector<kitti::Object> props = tracker.predicted_boxes(&track_ids, opt.refine_above);
          if (!props.empty()) {
            cv::Mat lg, rg;
            if (temporal) lg = left_grey; else cv::cvtColor(left, lg, cv::COLOR_BGR2GRAY);
            cv::cvtColor(right, rg, cv::COLOR_BGR2GRAY);
            std::vector<geometry::Box3d> boxes, occluders;  // occluders: every live track's box
            for (const auto& p : props) boxes.push_back(geometry::box_of(p));
            for (const auto& p : tracker.predicted_boxes(nullptr))
              if (p.score && *p.score >= aligner->options().occluder_min_score) occluders.push_back(geometry::box_of(p));
            std::vector<refine::AlignedBox> res;
            try {
              res = aligner->align(lg, rg, s.calib, boxes, occluders);
            } catch (const Error& e) {
              throw Error(lp + ": " + e.what());
            }
            std::vector<geometry::Box3d> now(boxes.size());
            for (size_t i = 0; i < res.size(); ++i) now[i] = res[i].moved(boxes[i]);
            if (temporal && !prev_grey.empty()) {
              // across the ray: the aligned boxes of the tracks that had a box on the previous frame
              std::vector<size_t> which;
              std::vector<geometry::Box3d> from, to, occ_before;
              for (size_t i = 0; i < res.size(); ++i)
                if (const auto it = prev_boxes.find(track_ids[i]); res[i].aligned && it != prev_boxes.end())
                  which.push_back(i), from.push_back(it->second), to.push_back(now[i]);
              for (const auto& [id, b] : prev_boxes) occ_before.push_back(b);
              std::vector<refine::AlignedBox> across;
              try {
                across = aligner->follow(lg, prev_grey, s.calib, to, from, occ_before);
              } catch (const Error& e) {
                throw Error(lp + ": " + e.what());
              }
              for (size_t j = 0; j < which.size(); ++j)
                if (across[j].aligned) now[which[j]] = across[j].moved(now[which[j]]);
            }
            std::vector<std::optional<kitti::Object>> meas(res.size());
            for (size_t i = 0; i < res.size(); ++i) {
              if (res[i].aligned) {
                kitti::Object o = props[i];
                o.x = now[i].x, o.z = now[i].z;
                meas[i] = o;
              }
              res[i].aligned ? ++sum.refined : ++sum.refine_failed;
            }
            tracker.add_refined(track_ids, meas);
          }
        }
        if (temporal) {
          prev_grey = left_grey;
          prev_boxes.clear();
          for (const auto& t : tracker.tracks())
            if (t.score >= aligner->options().occluder_min_score) prev_boxes[t.id] = geometry::box_of(t.box());
        }
        for (auto& r : tracker.frame_output()) {
          max_id = std::max(max_id, r.track_id);
          rows.push_back(std::move(r));
        }
        ++sum.frames;
        prog.frame = f + 1, prog.detector_runs = sum.detector_runs, prog.refined = sum.refined + sum.refine_failed;
        if (progress) progress(prog);
      }
      const std::string out = (fs::path(opt.out) / (s.name + ".txt")).string();
      kitti::write_tracking_file(out, rows);
      written.push_back(out);
      sum.rows += rows.size();
      sum.tracks += static_cast<size_t>(max_id + 1);
      ++sum.sequences;
      prog.sequences_done = sum.sequences;
    }
  } catch (...) {
    for (const auto& p : written) std::remove(p.c_str());
    throw;
  }
  if (det) sum.detector_seconds = det->stats().network_seconds;
  if (ref) sum.refine_seconds = ref->network_seconds();
  if (aligner) sum.refine_seconds = aligner->seconds();
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return sum;
}

}  // namespace snvc::track
