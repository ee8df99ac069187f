#include "snvc/detect/pipeline.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "snvc/detect/cascade_policy.hpp"
#include "snvc/detect/postprocess.hpp"
#include "snvc/error.hpp"
#include "snvc/kitti/label.hpp"
#include "snvc/kitti/split.hpp"
#include "snvc/kitti/velodyne.hpp"
#include "snvc/model/main_net.hpp"
#include "snvc/model/safetensors.hpp"
#include "snvc/refine/box_refiner.hpp"
#include "snvc/util/file_io.hpp"
#include "snvc/util/image_io.hpp"
#include "snvc/viz/box_pictures.hpp"

namespace snvc::detect {

namespace fs = std::filesystem;

FrameInput prepare_frame(const model::MainConfig& cfg, const cv::Mat& left_bgr, const cv::Mat& right_bgr,
                         const kitti::Calib& calib, const std::string& what) {
  if (left_bgr.empty() || right_bgr.empty()) throw Error(what + ": empty image");
  if (left_bgr.size() != right_bgr.size())
    throw Error(what + ": left and right images differ in size (" + std::to_string(left_bgr.cols) + "x" +
                std::to_string(left_bgr.rows) + " vs " + std::to_string(right_bgr.cols) + "x" +
                std::to_string(right_bgr.rows) + ")");
  FrameInput f;
  f.width = left_bgr.cols, f.height = left_bgr.rows;
  const double s = cfg.image_scale;
  const int sw = static_cast<int>(std::lround(f.width * s)), sh = static_cast<int>(std::lround(f.height * s));
  f.crop_y0 = cfg.crop_rows > 0 ? std::max(0, sh - cfg.crop_rows) : 0;
  f.used_w = sw, f.used_h = sh - f.crop_y0;
  const int H = cfg.input_hw[0], W = cfg.input_hw[1];
  if (f.used_w > W || f.used_h > H)
    throw Error(what + ": the " + std::to_string(f.width) + "x" + std::to_string(f.height) + " image scaled by " +
                std::to_string(s) + " is " + std::to_string(f.used_w) + "x" + std::to_string(f.used_h) +
                ", larger than the network input " + std::to_string(W) + "x" + std::to_string(H));
  Eigen::Matrix<double, 3, 4> P = calib.P[2];
  P.row(0) *= s;
  P.row(1) *= s;
  P.row(1) -= f.crop_y0 * P.row(2);
  f.P2 = P;
  f.fub = P(0, 0) * std::abs(calib.baseline());  // |b|: the cameras may be swapped (flip augmentation)
  // Bilinear resize with source = destination / s (border clamped), then normalise and pad; the same arithmetic
  // as tools/snvc_ref/main_fixtures.py (double, then float).
  std::vector<int> x0(static_cast<size_t>(sw)), x1(x0.size()), y0(static_cast<size_t>(f.used_h)), y1(y0.size());
  std::vector<double> wx(x0.size()), wy(y0.size());
  for (int x = 0; x < sw; ++x) {
    const double src = std::min(x / s, f.width - 1.0);
    x0[static_cast<size_t>(x)] = static_cast<int>(std::floor(src));
    x1[static_cast<size_t>(x)] = std::min(x0[static_cast<size_t>(x)] + 1, f.width - 1);
    wx[static_cast<size_t>(x)] = src - x0[static_cast<size_t>(x)];
  }
  for (int y = 0; y < f.used_h; ++y) {
    const double src = std::min((y + f.crop_y0) / s, f.height - 1.0);
    y0[static_cast<size_t>(y)] = static_cast<int>(std::floor(src));
    y1[static_cast<size_t>(y)] = std::min(y0[static_cast<size_t>(y)] + 1, f.height - 1);
    wy[static_cast<size_t>(y)] = src - y0[static_cast<size_t>(y)];
  }
  auto prep = [&](const cv::Mat& bgr, std::vector<float>& out) {
    out.assign(static_cast<size_t>(3) * H * W, 0.0f);  // 0 = the mean colour after normalisation
    for (int y = 0; y < f.used_h; ++y) {
      const auto* r0 = bgr.ptr<cv::Vec3b>(y0[static_cast<size_t>(y)]);
      const auto* r1 = bgr.ptr<cv::Vec3b>(y1[static_cast<size_t>(y)]);
      const double b = wy[static_cast<size_t>(y)];
      for (int x = 0; x < f.used_w; ++x) {
        const int a0 = x0[static_cast<size_t>(x)], a1 = x1[static_cast<size_t>(x)];
        const double a = wx[static_cast<size_t>(x)];
        for (int c = 0; c < 3; ++c) {  // RGB planes from BGR pixels
          const int k = 2 - c;
          const double top = r0[a0][k] / 255.0 * (1 - a) + r0[a1][k] / 255.0 * a;
          const double bot = r1[a0][k] / 255.0 * (1 - a) + r1[a1][k] / 255.0 * a;
          out[(static_cast<size_t>(c) * H + y) * W + x] =
              static_cast<float>(((top * (1 - b) + bot * b) - cfg.img_mean[c]) / cfg.img_std[c]);
        }
      }
    }
  };
  prep(left_bgr, f.left);
  prep(right_bgr, f.right);
  return f;
}

RefineBudget RefineBudget::parse(const std::string& text) {
  RefineBudget b;
  if (text == "all") return b;
  const size_t colon = text.find(':');
  const std::string kind = text.substr(0, colon);
  char* end = nullptr;
  const std::string num = colon == std::string::npos ? "" : text.substr(colon + 1);
  b.value = std::strtod(num.c_str(), &end);
  const bool number = !num.empty() && end == num.c_str() + num.size() && std::isfinite(b.value) && b.value >= 0;
  if (kind == "beyond" && number)
    b.kind = Kind::kBeyond;
  else if (kind == "top" && number && b.value >= 1 && b.value == std::floor(b.value))
    b.kind = Kind::kTop;
  else if (kind == "time" && number && b.value > 0)
    b.kind = Kind::kTime;
  else
    throw Error("refine budget '" + text + "' is not all, beyond:METRES, top:K or time:MILLISECONDS");
  return b;
}

std::string RefineBudget::str() const {
  char buf[64];
  switch (kind) {
    case Kind::kAll: return "all";
    case Kind::kBeyond: std::snprintf(buf, sizeof buf, "beyond %g m", value); return buf;
    case Kind::kTop: std::snprintf(buf, sizeof buf, "top %g", value); return buf;
    case Kind::kTime: std::snprintf(buf, sizeof buf, "%g ms per frame", value); return buf;
  }
  return "?";
}

namespace {

// The depth map at the original image size, KITTI depth convention: uint16 = round(metres * 256), 0 = none.
cv::Mat depth_png(const std::vector<float>& depth, const model::MainConfig& cfg, const FrameInput& f) {
  const int W = cfg.input_hw[1];
  cv::Mat used(f.used_h, f.used_w, CV_32F);
  for (int y = 0; y < f.used_h; ++y)
    for (int x = 0; x < f.used_w; ++x) used.at<float>(y, x) = depth[static_cast<size_t>(y) * W + x];
  const int top = static_cast<int>(std::lround(f.crop_y0 / cfg.image_scale));
  cv::Mat resized;
  cv::resize(used, resized, cv::Size(f.width, f.height - top), 0, 0, cv::INTER_NEAREST);
  cv::Mat out(f.height, f.width, CV_16U, cv::Scalar(0));
  for (int y = 0; y < resized.rows; ++y)
    for (int x = 0; x < f.width; ++x) {
      const double v = std::round(resized.at<float>(y, x) * 256.0);
      out.at<uint16_t>(y + top, x) = static_cast<uint16_t>(std::clamp(v, 0.0, 65535.0));
    }
  return out;
}

cv::Mat to_rgb(const cv::Mat& bgr) {
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

// The cascade on one frame: the boxes (descending score) the policy's budget selects go through V; x, z, ry, alpha
// (and with a rescoring policy the score) of the refined ones become what the policy makes of M's and V's box (M's
// 2D box is kept, as snvc refine keeps a proposal's); then the boxes are put back in descending score order.
void refine_boxes(refine::BoxRefiner& refiner, const CascadePolicy& policy, const cv::Mat& left_bgr,
                  const cv::Mat& right_bgr, const kitti::Calib& calib, std::vector<kitti::Object>& boxes,
                  Summary& sum) {
  const RefineBudget& budget = policy.budget;
  std::vector<size_t> chosen;
  size_t in_budget = 0;
  const size_t kept_before = sum.policy_kept;
  for (size_t b = 0; b < boxes.size(); ++b) {
    if (budget.kind == RefineBudget::Kind::kBeyond && !(boxes[b].z > budget.value)) continue;
    if (budget.kind == RefineBudget::Kind::kTop && ++in_budget > static_cast<size_t>(budget.value)) continue;
    if (!policy.needs_v(boxes[b])) {  // V's result would be discarded
      ++sum.policy_kept;
      continue;
    }
    chosen.push_back(b);
  }
  sum.refine_skipped += boxes.size() - chosen.size() - (sum.policy_kept - kept_before);
  if (chosen.empty()) return;
  const bool vs = refiner.config().sampled();  // V-S samples M's volume, not the images
  const cv::Mat left = vs ? cv::Mat() : to_rgb(left_bgr), right = vs ? cv::Mat() : to_rgb(right_bgr);
  const size_t step = budget.kind == RefineBudget::Kind::kTime ? static_cast<size_t>(refiner.batch()) : chosen.size();
  double spent_ms = 0, last_ms = 0;
  for (size_t c0 = 0; c0 < chosen.size(); c0 += step) {
    if (budget.kind == RefineBudget::Kind::kTime && c0 > 0 && spent_ms + last_ms > budget.value) {
      sum.refine_skipped += chosen.size() - c0;
      break;
    }
    std::vector<geometry::Box3d> in;
    const size_t c1 = std::min(chosen.size(), c0 + step);
    for (size_t c = c0; c < c1; ++c) {
      const auto& o = boxes[chosen[c]];
      in.push_back({o.h, o.w, o.l, o.x, o.y, o.z, o.ry});
    }
    const double before = refiner.network_seconds();
    const auto res = refiner.refine(left, right, calib, in);
    last_ms = (refiner.network_seconds() - before) * 1e3;
    spent_ms += last_ms;
    for (size_t c = c0; c < c1; ++c) {
      const auto& r = res[c - c0];
      kitti::Object& o = boxes[chosen[c]];
      switch (r.kind) {
        case refine::BoxRefiner::Result::Kind::kRefined: {
          kitti::Object v = o;
          v.x = r.x, v.z = r.z, v.ry = r.ry;
          o = policy.apply(o, v);
          ++sum.refined;
          break;
        }
        case refine::BoxRefiner::Result::Kind::kFiltered: ++sum.refine_filtered; break;
        case refine::BoxRefiner::Result::Kind::kPassedThrough: ++sum.refine_passed; break;
      }
    }
  }
  sum.refine_seconds = refiner.network_seconds();
  std::stable_sort(boxes.begin(), boxes.end(), [](const kitti::Object& a, const kitti::Object& b) {
    return a.score.value_or(0) > b.score.value_or(0);
  });
}

}  // namespace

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
    const fs::path c = root / "calib" / (id + ".txt");
    if (!fs::is_regular_file(c)) throw InputError(c.string(), 0, "calibration not found (frame " + id + ")");
    calibs.push_back(kitti::read_calib_file(c.string()));
  }
  if (opt.score && !(*opt.score >= 0 && *opt.score < 1)) throw Error("--score must be in [0, 1)");
  if (opt.max_boxes && *opt.max_boxes < 1) throw Error("--max-boxes must be at least 1");
  const CascadePolicy policy =
      opt.refine_policy.empty() ? CascadePolicy::take_v(opt.budget) : CascadePolicy::read(opt.refine_policy);
  if (!opt.refine_policy.empty()) sum.policy = policy.str();
  // The output folders, before the network build: <id>.txt, <id>.png (depth), <id>_bev.png.
  size_t longest_id = 0;
  for (const auto& id : ids) longest_id = std::max(longest_id, id.size());
  for (const auto& d : {opt.out, opt.depth_out, opt.bev_out})
    if (!d.empty()) util::prepare_output_dir(d, longest_id + 8);

  // ---- 2. the network
  model::MainConfig cfg;
  std::unique_ptr<model::SafeTensors> weights;
  if (opt.random_weights) {
    cfg = model::MainConfig::preset_named(opt.preset);
  } else {
    if (opt.weights.empty()) throw Error("no weight file given (--weights FILE, or --random-weights SEED)");
    weights = std::make_unique<model::SafeTensors>(model::SafeTensors::read(opt.weights));
    const auto meta = weights->metadata().find("snvc_config");
    if (meta == weights->metadata().end())
      throw Error(opt.weights + ": not an snvc weight file (no \"snvc_config\" in the safetensors metadata)");
    if (model::model_kind(meta->second, opt.weights) != "snvc-m")
      throw Error(opt.weights + ": holds a Vernier network (V-A or V-S), not the main-scale network M");
    cfg = model::MainConfig::from_json(meta->second, opt.weights);
  }
  if (opt.score) cfg.score_threshold = *opt.score;
  if (opt.max_boxes) cfg.max_boxes = *opt.max_boxes;
  sum.preset = cfg.preset;
  vk::ContextOptions copt;
  copt.device = opt.device;
  vk::Context ctx(copt);
  sum.device = ctx.info().name;
  model::MainNetOptions mo;
  mo.depth_map = !opt.depth_out.empty();
  mo.keep_gv = opt.refine == "vs";
  std::unique_ptr<model::MainNet> net;
  try {
    net = weights ? std::make_unique<model::MainNet>(ctx, cfg, *weights, 1, mo)
                  : std::make_unique<model::MainNet>(ctx, cfg, *opt.random_weights, 1, mo);
  } catch (const Error& e) {
    throw Error(std::string(e.what()) + (weights ? " (weights " + opt.weights + " do not fit their config)" : ""));
  }
  sum.activation_bytes = net->arena_bytes();
  std::unique_ptr<refine::BoxRefiner> refiner;
  if (opt.refine == "va" || opt.refine == "vs") {
    const std::string want = "snvc-" + opt.refine, name = opt.refine == "va" ? "V-A" : "V-S";
    if (opt.refine_weights.empty())
      throw Error("--refine " + opt.refine + " needs " + name + " weights (--refine-weights FILE)");
    const auto vw = model::SafeTensors::read(opt.refine_weights);
    const auto meta = vw.metadata().find("snvc_config");
    if (meta != vw.metadata().end()) {
      const std::string kind = model::model_kind(meta->second, opt.refine_weights);
      if (kind != want)
        throw Error(opt.refine_weights + ": holds " + (kind == "snvc-m" ? std::string("the main-scale network M") :
                    kind == "snvc-va" ? std::string("V-A") : std::string("V-S")) + ", not " + name +
                    " (--refine " + opt.refine + ")");
    }
    refiner = std::make_unique<refine::BoxRefiner>(ctx, vw, opt.refine_batch, net.get());
  } else if (opt.refine != "none") {
    throw Error("--refine '" + opt.refine + "' is not none, va or vs");
  }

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
      const FrameInput f = prepare_frame(cfg, left_bgr, right_bgr, calibs[i], lp);
      const auto tn = std::chrono::steady_clock::now();
      net->run(f.left, f.right, {model::main_geometry(cfg, f.P2, f.fub)});
      const auto cls = net->read("bbox_cls"), reg = net->read("bbox_reg");
      sum.network_seconds += since(tn);
      auto boxes = postprocess(cfg, cls.data(), reg.data(), calibs[i].P[2], f.width, f.height);
      if (refiner) refine_boxes(*refiner, policy, left_bgr, right_bgr, calibs[i], boxes, sum);
      const std::string lab = (fs::path(opt.out) / (id + ".txt")).string();
      kitti::write_label_file(lab, boxes);
      written.push_back(lab);
      if (!opt.depth_out.empty()) {
        const std::string p = (fs::path(opt.depth_out) / (id + ".png")).string();
        viz::write_png(p, depth_png(net->read("depth"), cfg, f));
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
  sum.frames = ids.size();
  sum.seconds = since(t0);
  return sum;
}

}  // namespace snvc::detect
