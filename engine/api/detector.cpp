// snvc::Detector: M on one stereo frame held in memory (detect::prepare_frame, the network, detect::postprocess),
// then optionally the cascade: the boxes the budget or policy selects go through V (refine::BoxRefiner).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "api/image_view.hpp"
#include "snvc/detect/cascade_policy.hpp"
#include "snvc/detect/frame_input.hpp"
#include "snvc/detect/postprocess.hpp"
#include "snvc/eval/kitti_eval.hpp"
#include "snvc/eval/report.hpp"
#include "snvc/geometry/roi.hpp"
#include "snvc/model/main_net.hpp"
#include "snvc/refine/box_refiner.hpp"
#include "snvc/refine/stereo_align.hpp"
#include "snvc/snvc.hpp"
#include "snvc/vk/context.hpp"

namespace snvc {

namespace {

double since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// The depth map at the original image size, KITTI depth convention: uint16 = round(metres * 256), 0 = none.
cv::Mat depth_png(const std::vector<float>& depth, const model::MainConfig& cfg, const detect::FrameInput& f) {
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

}  // namespace

struct Detector::Impl {
  model::MainConfig cfg;
  vk::Context ctx;
  std::unique_ptr<model::MainNet> net;
  std::unique_ptr<refine::BoxRefiner> refiner;
  std::unique_ptr<refine::StereoAligner> aligner;
  detect::CascadePolicy policy;
  std::string policy_text;
  bool depth = false;
  cv::Mat last_depth;
  DetectorStats stats;

  Impl(const model::MainConfig& c, const DetectorOptions& o) : cfg(c), ctx(context_options(o)) {
    if (o.score) {
      if (!(*o.score >= 0 && *o.score < 1)) throw Error("the score threshold must be in [0, 1)");
      cfg.score_threshold = *o.score;
    }
    if (o.max_boxes) {
      if (*o.max_boxes < 1) throw Error("the box limit must be at least 1");
      cfg.max_boxes = *o.max_boxes;
    }
    depth = o.depth_map;
    policy = o.refine_policy.empty() ? detect::CascadePolicy::take_v(detect::RefineBudget::parse(o.refine_budget))
                                     : detect::CascadePolicy::read(o.refine_policy);
    if (!o.refine_policy.empty()) policy_text = policy.str();
  }
  static vk::ContextOptions context_options(const DetectorOptions& o) {
    vk::ContextOptions c;
    c.device = o.device;
    return c;
  }
  model::MainNetOptions net_options(const DetectorOptions& o, const model::WeightFile* v) const {
    model::MainNetOptions mo;
    mo.depth_map = o.depth_map;
    mo.keep_gv = v && v->kind == model::WeightKind::kVernierS;
    return mo;
  }
  void build_refiner(const DetectorOptions& o, const model::WeightFile* v) {
    if (v) refiner = std::make_unique<refine::BoxRefiner>(ctx, *v, o.refine_batch, net.get());
    if (o.refine_align) aligner = std::make_unique<refine::StereoAligner>(ctx);
  }

  std::vector<size_t> select(const std::vector<kitti::Object>& boxes);
  void refine_boxes(const cv::Mat& left_bgr, const cv::Mat& right_bgr, const kitti::Calib& calib,
                    std::vector<kitti::Object>& boxes);
  void align_boxes(const cv::Mat& left_bgr, const cv::Mat& right_bgr, const kitti::Calib& calib,
                   std::vector<kitti::Object>& boxes);
};

namespace {

void sort_by_score(std::vector<kitti::Object>& boxes) {
  std::stable_sort(boxes.begin(), boxes.end(), [](const kitti::Object& a, const kitti::Object& b) {
    return a.score.value_or(0) > b.score.value_or(0);
  });
}

}  // namespace

// The boxes (descending score) the policy's budget selects and whose V result the policy would use.
std::vector<size_t> Detector::Impl::select(const std::vector<kitti::Object>& boxes) {
  using detect::RefineBudget;
  const RefineBudget& budget = policy.budget;
  std::vector<size_t> chosen;
  size_t in_budget = 0;
  for (size_t b = 0; b < boxes.size(); ++b) {
    if (budget.kind == RefineBudget::Kind::kBeyond && !(boxes[b].z > budget.value)) {
      ++stats.outside_budget;
      continue;
    }
    if (budget.kind == RefineBudget::Kind::kTop && ++in_budget > static_cast<size_t>(budget.value)) {
      ++stats.outside_budget;
      continue;
    }
    if (!policy.needs_v(boxes[b])) {  // V's result would be discarded
      ++stats.kept_by_policy;
      continue;
    }
    chosen.push_back(b);
  }
  return chosen;
}

// The cascade with stereo alignment as V: every selected box of the frame in one device run (a time budget has
// nothing to split: the frame's alignment is one dispatch). A box with too few visible points passes through;
// one that the frame's other detections hide also gets a lower score.
void Detector::Impl::align_boxes(const cv::Mat& left_bgr, const cv::Mat& right_bgr, const kitti::Calib& calib,
                                 std::vector<kitti::Object>& boxes) {
  const std::vector<size_t> chosen = select(boxes);
  if (chosen.empty()) return;
  cv::Mat left, right;
  cv::cvtColor(left_bgr, left, cv::COLOR_BGR2GRAY);
  cv::cvtColor(right_bgr, right, cv::COLOR_BGR2GRAY);
  std::vector<geometry::Box3d> in, occluders;
  for (size_t b : chosen) in.push_back(geometry::box_of(boxes[b]));
  for (const auto& o : boxes)
    if (o.score && *o.score >= aligner->options().occluder_min_score) occluders.push_back(geometry::box_of(o));
  const auto res = aligner->align(left, right, calib, in, occluders);
  for (size_t c = 0; c < chosen.size(); ++c) {
    kitti::Object& o = boxes[chosen[c]];
    if (!res[c].aligned) {
      ++stats.not_seen;
      if (res[c].hidden) {
        if (o.score) *o.score *= policy.hidden_score;
        ++stats.hidden;
      }
      continue;
    }
    const geometry::Box3d m = res[c].moved(in[c]);
    kitti::Object v = o;
    v.x = m.x, v.z = m.z;
    o = policy.apply(o, v);
    ++stats.refined;
  }
  stats.refine_seconds = aligner->seconds();
  sort_by_score(boxes);
}

// The cascade on one frame: the boxes (descending score) the policy's budget selects go through V; x, z, ry, alpha
// (and with a rescoring policy the score) of the refined ones become what the policy makes of M's and V's box (M's
// 2D box is kept, as snvc refine keeps a proposal's); then the boxes are put back in descending score order.
void Detector::Impl::refine_boxes(const cv::Mat& left_bgr, const cv::Mat& right_bgr, const kitti::Calib& calib,
                                  std::vector<kitti::Object>& boxes) {
  using detect::RefineBudget;
  const RefineBudget& budget = policy.budget;
  const std::vector<size_t> chosen = select(boxes);
  if (chosen.empty()) return;
  const bool vs = refiner->config().sampled();  // V-S samples M's volume, not the images
  cv::Mat left, right;
  if (!vs) cv::cvtColor(left_bgr, left, cv::COLOR_BGR2RGB), cv::cvtColor(right_bgr, right, cv::COLOR_BGR2RGB);
  const size_t step = budget.kind == RefineBudget::Kind::kTime ? static_cast<size_t>(refiner->batch()) : chosen.size();
  double spent_ms = 0, last_ms = 0;
  for (size_t c0 = 0; c0 < chosen.size(); c0 += step) {
    if (budget.kind == RefineBudget::Kind::kTime && c0 > 0 && spent_ms + last_ms > budget.value) {
      stats.outside_budget += chosen.size() - c0;
      break;
    }
    std::vector<geometry::Box3d> in;
    const size_t c1 = std::min(chosen.size(), c0 + step);
    for (size_t c = c0; c < c1; ++c) in.push_back(geometry::box_of(boxes[chosen[c]]));
    const double before = refiner->network_seconds();
    const auto res = refiner->refine(left, right, calib, in);
    last_ms = (refiner->network_seconds() - before) * 1e3;
    spent_ms += last_ms;
    for (size_t c = c0; c < c1; ++c) {
      const auto& r = res[c - c0];
      kitti::Object& o = boxes[chosen[c]];
      switch (r.kind) {
        case refine::BoxRefiner::Result::Kind::kRefined: {
          kitti::Object v = o;
          v.x = r.x, v.z = r.z, v.ry = r.ry;
          o = policy.apply(o, v);
          ++stats.refined;
          break;
        }
        case refine::BoxRefiner::Result::Kind::kFiltered: ++stats.filtered; break;
        case refine::BoxRefiner::Result::Kind::kPassedThrough: ++stats.not_seen; break;
      }
    }
  }
  stats.refine_seconds = refiner->network_seconds();
  sort_by_score(boxes);
}

namespace {

// The V weights of the cascade, checked against M before anything is built.
std::unique_ptr<model::WeightFile> open_refine_weights(const DetectorOptions& o) {
  if (o.refine_align && !o.refine_weights.empty())
    throw Error("the cascade takes one V: refine_weights or refine_align, not both");
  if (o.refine_weights.empty()) {
    if (!o.refine_policy.empty() && !o.refine_align)
      throw Error("a cascade policy needs a V (refine_weights or refine_align)");
    return nullptr;
  }
  auto v = std::make_unique<model::WeightFile>(model::open_weights(o.refine_weights));
  model::require_vernier(*v, "the cascade's refine_weights");
  return v;
}

}  // namespace

Detector::Detector(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

Detector::Detector(const std::string& weights, const DetectorOptions& o) {
  const model::WeightFile w = model::open_weights(weights);
  model::require_kind(w, model::WeightKind::kMain, "the detector's weights");
  const auto v = open_refine_weights(o);
  impl_ = std::make_unique<Impl>(w.main, o);
  try {
    impl_->net = std::make_unique<model::MainNet>(impl_->ctx, impl_->cfg, w.tensors, 1, impl_->net_options(o, v.get()));
  } catch (const Error& e) {
    throw Error(std::string(e.what()) + " (weights " + weights + " do not fit their config)");
  }
  impl_->build_refiner(o, v.get());
}

Detector Detector::random(const std::string& preset, uint32_t seed, const DetectorOptions& o) {
  const auto v = open_refine_weights(o);
  auto impl = std::make_unique<Impl>(model::MainConfig::preset_named(preset), o);
  impl->net = std::make_unique<model::MainNet>(impl->ctx, impl->cfg, seed, 1, impl->net_options(o, v.get()));
  impl->build_refiner(o, v.get());
  return Detector(std::move(impl));
}

Detector::~Detector() = default;
Detector::Detector(Detector&&) noexcept = default;
Detector& Detector::operator=(Detector&&) noexcept = default;

std::vector<Box> Detector::detect(const cv::Mat& left_bgr, const cv::Mat& right_bgr, const Calibration& calib) {
  api::check_pair(left_bgr, right_bgr);
  Impl& d = *impl_;
  const detect::FrameInput f = detect::prepare_frame(d.cfg, left_bgr, right_bgr, calib, "stereo frame");
  const auto t0 = std::chrono::steady_clock::now();
  d.net->run(f.left, f.right, {model::main_geometry(d.cfg, f.P2, f.fub)});
  const auto cls = d.net->read("bbox_cls"), reg = d.net->read("bbox_reg");
  d.stats.network_seconds += since(t0);
  auto boxes = detect::postprocess(d.cfg, cls.data(), reg.data(), calib.P[2], f.width, f.height);
  if (d.depth) d.last_depth = depth_png(d.net->read("depth"), d.cfg, f);
  if (d.refiner) d.refine_boxes(left_bgr, right_bgr, calib, boxes);
  if (d.aligner) d.align_boxes(left_bgr, right_bgr, calib, boxes);
  ++d.stats.frames;
  d.stats.boxes += boxes.size();
  return boxes;
}

std::vector<Box> Detector::detect(const ImageView& left, const ImageView& right, const Calibration& calib) {
  const cv::Mat l = api::to_mat(left, ImageView::Order::kBGR, "left image");  // left first: its error first
  const cv::Mat r = api::to_mat(right, ImageView::Order::kBGR, "right image");
  return detect(l, r, calib);
}

const cv::Mat& Detector::last_depth_map() const {
  if (!impl_->depth) throw Error("the detector keeps no depth map (DetectorOptions::depth_map is off)");
  return impl_->last_depth;
}
const model::MainConfig& Detector::config() const { return impl_->cfg; }
std::string Detector::policy() const { return impl_->policy_text; }
std::string Detector::device() const { return impl_->ctx.info().name; }
uint64_t Detector::activation_bytes() const { return impl_->net->arena_bytes(); }
const DetectorStats& Detector::stats() const { return impl_->stats; }

std::string evaluate_json(const std::string& gt_dir, const std::string& det_dir, const std::string& split_file,
                          const std::vector<std::string>& classes) {
  std::vector<std::string> names;
  for (const auto& c : classes) names.push_back(eval::class_spec(c).name);  // throws for unknown classes
  const auto result = eval::evaluate(eval::load_frames(gt_dir, det_dir, split_file), names);
  return eval::format_json(result, gt_dir, det_dir, split_file);
}

}  // namespace snvc
