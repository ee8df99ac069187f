// snvc::Refiner: V-A through refine::BoxRefiner on one frame held in memory.
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "api/image_view.hpp"
#include "snvc/detect/frame_input.hpp"
#include "snvc/geometry/roi.hpp"
#include "snvc/model/main_net.hpp"
#include "snvc/refine/box_refiner.hpp"
#include "snvc/refine/postprocess.hpp"
#include "snvc/snvc.hpp"
#include "snvc/vk/context.hpp"

namespace snvc {

const char* status_name(RefinedBox::Status s) {
  switch (s) {
    case RefinedBox::Status::kRefined: return "refined";
    case RefinedBox::Status::kFiltered: return "filtered";
    case RefinedBox::Status::kNotSeen: return "not seen";
  }
  return "?";
}

struct Refiner::Impl {
  vk::Context ctx;
  std::unique_ptr<model::MainNet> m;  // V-S: the M whose volume it samples
  model::MainConfig m_cfg;
  std::unique_ptr<refine::BoxRefiner> refiner;
  explicit Impl(const vk::ContextOptions& o) : ctx(o) {}
};

Refiner::Refiner(const std::string& weights, const RefinerOptions& options) {
  const model::WeightFile w = model::open_weights(weights);
  model::require_vernier(w, "snvc::Refiner");
  const bool vs = w.kind == model::WeightKind::kVernierS;
  std::unique_ptr<model::WeightFile> m;
  if (vs) {
    if (options.main_weights.empty())
      throw Error(weights + ": V-S weights sample M's geometric volume: give M's weights (RefinerOptions::main_weights)");
    m = std::make_unique<model::WeightFile>(model::open_weights(options.main_weights));
    model::require_kind(*m, model::WeightKind::kMain, "RefinerOptions::main_weights");
  } else if (!options.main_weights.empty()) {
    throw Error("RefinerOptions::main_weights is for V-S weights; " + weights + " holds V-A");
  }
  vk::ContextOptions copt;
  copt.device = options.device;
  impl_ = std::make_unique<Impl>(copt);
  if (m) {
    impl_->m_cfg = m->main;
    model::MainNetOptions mo;
    mo.keep_gv = true;
    try {
      impl_->m = std::make_unique<model::MainNet>(impl_->ctx, impl_->m_cfg, m->tensors, 1, mo);
    } catch (const Error& e) {
      throw Error(std::string(e.what()) + " (weights " + options.main_weights + " do not fit their config)");
    }
  }
  impl_->refiner = std::make_unique<refine::BoxRefiner>(
      impl_->ctx, w, options.batch, impl_->m.get(),
      options.center_only ? refine::PartsMode::kCenter : refine::PartsMode::kAll);
}

Refiner::~Refiner() = default;
Refiner::Refiner(Refiner&&) noexcept = default;
Refiner& Refiner::operator=(Refiner&&) noexcept = default;

std::vector<RefinedBox> Refiner::refine(const cv::Mat& left_bgr, const cv::Mat& right_bgr, const Calibration& calib,
                                        const std::vector<Box>& boxes) {
  api::check_pair(left_bgr, right_bgr);
  std::vector<geometry::Box3d> in;
  in.reserve(boxes.size());
  for (size_t i = 0; i < boxes.size(); ++i) {
    const Box& b = boxes[i];
    const double v[7] = {b.h, b.w, b.l, b.x, b.y, b.z, b.ry};
    for (double x : v)
      if (!std::isfinite(x)) throw Error("box " + std::to_string(i) + ": h, w, l, x, y, z and ry must be finite");
    if (!(b.h > 0 && b.w > 0 && b.l > 0))
      throw Error("box " + std::to_string(i) + ": h, w and l must be positive");
    in.push_back(geometry::box_of(b));
  }
  cv::Mat rgb[2];
  if (impl_->m) {  // V-S: M's volume of this frame first (V-S reads it, not the images)
    const detect::FrameInput f = detect::prepare_frame(impl_->m_cfg, left_bgr, right_bgr, calib, "stereo frame");
    impl_->m->run(f.left, f.right, {model::main_geometry(impl_->m_cfg, f.P2, f.fub)});
  } else {
    cv::cvtColor(left_bgr, rgb[0], cv::COLOR_BGR2RGB);
    cv::cvtColor(right_bgr, rgb[1], cv::COLOR_BGR2RGB);
  }
  const auto res = impl_->refiner->refine(rgb[0], rgb[1], calib, in);
  std::vector<RefinedBox> out(boxes.size());
  for (size_t i = 0; i < boxes.size(); ++i) {
    const auto& r = res[i];
    RefinedBox& o = out[i];
    o.box = boxes[i];
    using K = refine::BoxRefiner::Result::Kind;
    o.status = r.kind == K::kRefined    ? RefinedBox::Status::kRefined
               : r.kind == K::kFiltered ? RefinedBox::Status::kFiltered
                                        : RefinedBox::Status::kNotSeen;
    o.why = r.why;
    if (r.kind != K::kPassedThrough) {
      o.part_confidence.assign(r.detail.conf.begin(), r.detail.conf.end());
      o.rotation = r.detail.phi;
    }
    if (r.kind == K::kRefined) {
      o.box.x = r.x, o.box.z = r.z, o.box.ry = r.ry;
      o.box.alpha = refine::alpha_of(r.x, r.z, r.ry);
    }
  }
  return out;
}

std::vector<RefinedBox> Refiner::refine(const ImageView& left, const ImageView& right, const Calibration& calib,
                                        const std::vector<Box>& boxes) {
  const cv::Mat l = api::to_mat(left, ImageView::Order::kBGR, "left image");  // left first: its error first
  const cv::Mat r = api::to_mat(right, ImageView::Order::kBGR, "right image");
  return refine(l, r, calib, boxes);
}

const model::Config& Refiner::config() const { return impl_->refiner->config(); }
std::string Refiner::device() const { return impl_->ctx.info().name; }
double Refiner::network_seconds() const { return impl_->refiner->network_seconds(); }

}  // namespace snvc
