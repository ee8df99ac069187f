#include "folders/detect_pipeline.hpp"

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "snvc/detect/cascade_policy.hpp"
#include "snvc/error.hpp"
#include "snvc/kitti/label.hpp"
#include "snvc/kitti/split.hpp"
#include "snvc/kitti/velodyne.hpp"
#include "snvc/model/weight_file.hpp"
#include "snvc/snvc.hpp"
#include "snvc/util/file_io.hpp"
#include "snvc/util/image_io.hpp"
#include "snvc/viz/box_pictures.hpp"

namespace snvc::detect {

namespace fs = std::filesystem;

Summary run(const Options& opt, const std::function<void(const Progress&)>& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  auto since = [](auto t) { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count(); };
  Summary sum;
  // ---- 1. inputs
  for (const char* sub : {"image_2", "image_3", "calib"})
    if (!fs::is_directory(fs::path(opt.data) / sub))
      throw InputError((fs::path(opt.data) / sub).string(), 0,
                       "folder not found (--data is a KITTI split folder with image_2/, image_3/ and calib/)");
  std::vector<std::string> ids;
  if (!opt.split.empty()) {
    ids = kitti::read_split_file(opt.split);
  } else {
    for (const auto& e : fs::directory_iterator(fs::path(opt.data) / "image_2"))
      if (e.is_regular_file() && e.path().extension() == ".png") ids.push_back(e.path().stem().string());
    std::sort(ids.begin(), ids.end());
    if (ids.empty()) throw InputError((fs::path(opt.data) / "image_2").string(), 0, "no <id>.png images");
  }
  const fs::path root(opt.data);
  std::vector<kitti::Calib> calibs;
  for (const auto& id : ids) {
    for (const char* sub : {"image_2", "image_3"}) {
      const fs::path p = root / sub / (id + ".png");
      if (!fs::is_regular_file(p)) throw InputError(p.string(), 0, "image not found (frame " + id + ")");
    }
    const std::string left = (root / "image_2" / (id + ".png")).string(), right = (root / "image_3" / (id + ".png")).string();
    util::check_image_pair(left, right);
    // Each image decoded once here too (~15 ms for a KITTI PNG, against seconds of M per frame), so that a broken
    // file is reported before the network build rather than after hours of other frames.
    for (const auto& p : {left, right}) util::read_bgr(p);
    const fs::path c = root / "calib" / (id + ".txt");
    if (!fs::is_regular_file(c)) throw InputError(c.string(), 0, "calibration not found (frame " + id + ")");
    calibs.push_back(kitti::read_calib_file(c.string()));
  }
  if (opt.score && !(*opt.score >= 0 && *opt.score < 1)) throw Error("--score must be in [0, 1)");
  if (opt.max_boxes && *opt.max_boxes < 1) throw Error("--max-boxes must be at least 1");
  if (!opt.refine_policy.empty()) CascadePolicy::read(opt.refine_policy);  // its errors before the network build
  // The output folders, before the network build: <id>.txt, <id>.png (depth), <id>_bev.png.
  size_t longest_id = 0;
  for (const auto& id : ids) longest_id = std::max(longest_id, id.size());
  for (const auto& d : {opt.out, opt.depth_out, opt.bev_out})
    if (!d.empty()) util::prepare_output_dir(d, longest_id + 8);

  // ---- 2. the networks (snvc::Detector: M, and V with --refine va|vs|align)
  DetectorOptions dopt;
  dopt.device = opt.device;
  dopt.score = opt.score;
  dopt.max_boxes = opt.max_boxes;
  dopt.depth_map = !opt.depth_out.empty();
  if (opt.refine == "va" || opt.refine == "vs") {
    const bool va = opt.refine == "va";
    if (opt.refine_weights.empty())
      throw Error("--refine " + opt.refine + " needs " + (va ? "V-A" : "V-S") + " weights (--refine-weights FILE)");
    // The kind first (a small read), so that a wrong file fails before M is built.
    model::require_kind(model::open_weights(opt.refine_weights),
                        va ? model::WeightKind::kVernierA : model::WeightKind::kVernierS, "--refine " + opt.refine);
    dopt.refine_weights = opt.refine_weights;
    dopt.refine_batch = opt.refine_batch;
    dopt.refine_budget = opt.budget.spec();
    dopt.refine_policy = opt.refine_policy;
  } else if (opt.refine == "align") {
    if (!opt.refine_weights.empty()) throw Error("--refine align takes no weights (--refine-weights)");
    dopt.refine_align = true;
    dopt.refine_budget = opt.budget.spec();
    dopt.refine_policy = opt.refine_policy;
  } else if (opt.refine != "none") {
    throw Error("--refine '" + opt.refine + "' is not none, va, vs or align");
  }
  if (!opt.random_weights && opt.weights.empty())
    throw Error("no weight file given (--weights FILE, or --random-weights SEED)");
  Detector det = opt.random_weights ? Detector::random(opt.preset, *opt.random_weights, dopt)
                                    : Detector(opt.weights, dopt);
  const model::MainConfig& cfg = det.config();
  sum.preset = cfg.preset;
  sum.device = det.device();
  sum.activation_bytes = det.activation_bytes();

  // ---- 3. frames
  std::vector<std::string> written;
  Progress prog;
  prog.frames_total = ids.size();
  try {
    for (size_t i = 0; i < ids.size(); ++i) {
      const std::string& id = ids[i];
      const std::string lp = (root / "image_2" / (id + ".png")).string();
      // Each image is read once: M's input and, with --refine va, V-A's crops.
      const cv::Mat left_bgr = util::read_bgr(lp), right_bgr = util::read_bgr((root / "image_3" / (id + ".png")).string());
      std::vector<kitti::Object> boxes;
      try {
        boxes = det.detect(left_bgr, right_bgr, calibs[i]);
      } catch (const Error& e) {
        throw Error(lp + ": " + e.what());
      }
      const std::string lab = (fs::path(opt.out) / (id + ".txt")).string();
      kitti::write_label_file(lab, boxes);
      written.push_back(lab);
      if (!opt.depth_out.empty()) {
        const std::string p = (fs::path(opt.depth_out) / (id + ".png")).string();
        viz::write_png(p, det.last_depth_map());
        written.push_back(p);
      }
      if (!opt.bev_out.empty()) {
        std::vector<viz::BoxSet> sets;
        const fs::path gt = root / "label_2" / (id + ".txt");
        if (fs::exists(gt)) {
          std::vector<kitti::Object> g;
          for (auto& o : kitti::read_label_file(gt.string()))
            if (o.type != "DontCare") g.push_back(std::move(o));
          sets.push_back({"ground truth", cv::Scalar(60, 220, 60), g});
        }
        sets.push_back({"detected", cv::Scalar(0, 220, 255), boxes});
        const fs::path vp = root / "velodyne" / (id + ".bin");
        std::vector<Eigen::Vector3d> lidar;
        if (calibs[i].has_velo && fs::exists(vp)) lidar = kitti::read_velodyne_rect(vp.string(), calibs[i]);
        const double rx = std::max(std::abs(cfg.grid_x[0]), std::abs(cfg.grid_x[1])) + 5, rz = cfg.grid_z[1] + 5;
        const std::string p = (fs::path(opt.bev_out) / (id + "_bev.png")).string();
        viz::write_png(p, viz::draw_bev(sets, lidar, rx, rz, id));
        written.push_back(p);
      }
      sum.boxes += boxes.size();
      prog.frames_done = i + 1, prog.boxes = sum.boxes, prog.elapsed_s = since(t0);
      if (progress) progress(prog);
    }
  } catch (...) {
    for (const auto& p : written) std::remove(p.c_str());
    throw;
  }
  const DetectorStats& st = det.stats();
  sum.network_seconds = st.network_seconds;
  sum.refined = st.refined, sum.refine_filtered = st.filtered, sum.refine_passed = st.not_seen;
  sum.refine_skipped = st.outside_budget, sum.policy_kept = st.kept_by_policy, sum.refine_hidden = st.hidden;
  sum.refine_seconds = st.refine_seconds;
  sum.policy = det.policy();
  sum.frames = ids.size();
  sum.seconds = since(t0);
  return sum;
}

}  // namespace snvc::detect
