#include "snvc/ops/depth_softmax.hpp"

#include <algorithm>

#include "snvc/error.hpp"
#include "split.hpp"

namespace snvc::ops {

namespace {

// Push constants shared by the three shaders (depth_softmax, depth_softmax_stats, depth_softmax_apply).
struct Push {
  uint32_t e2;              // pixels in the box
  uint32_t Dc;              // planes in this binding (all D when fused)
  uint32_t j0;              // first plane (index labels)
  uint32_t P;               // plane stride H*W
  uint32_t sl, sd;          // per-sample strides of logits/probs (D*H*W) and of depth / state (H*W)
  uint32_t kl, kb, kp, kd;  // skews of logits, labels, probs, depth
};

// [N, 1, D, H, W] -> [N, D, H, W]; other shapes unchanged.
vk::Shape squeeze(const vk::Shape& s) {
  if (s.size() == 5 && s[1] == 1) return {s[0], s[2], s[3], s[4]};
  return s;
}

}  // namespace

void depth_softmax(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& logits, const vk::Tensor* probs,
                   const vk::Tensor* depth, const vk::Tensor* labels) {
  const std::string what = "depth_softmax(" + logits.name() + ")";
  const vk::Shape s = squeeze(logits.shape());
  if (s.size() != 4)
    throw Error(what + ": logits have shape " + vk::shape_str(logits.shape()) +
                ", expected [N, D, H, W] or [N, 1, D, H, W]");
  if (!probs && !depth) throw Error(what + ": neither probs nor depth requested");
  const int64_t N = s[0], D = s[1], P = s[2] * s[3];
  if (probs && squeeze(probs->shape()) != s)
    throw Error(what + ": probs '" + probs->name() + "' have shape " + vk::shape_str(probs->shape()) +
                ", expected " + vk::shape_str(s));
  if (depth && depth->shape() != vk::Shape{N, s[2], s[3]} && depth->shape() != vk::Shape{N, 1, s[2], s[3]})
    throw Error(what + ": depth '" + depth->name() + "' has shape " + vk::shape_str(depth->shape()) +
                ", expected " + vk::shape_str({N, s[2], s[3]}));
  if (labels && labels->numel() != D)
    throw Error(what + ": labels '" + labels->name() + "' hold " + std::to_string(labels->numel()) +
                " values for " + std::to_string(D) + " planes");
  if (logits.numel() >= (int64_t{1} << 32))
    throw Error(what + ": tensors of 2^32 elements or more are not supported (32-bit indices)");
  const bool use_labels = depth && labels;
  const int64_t lim = detail::span_limit(ctx);
  const int64_t lim4 = static_cast<int64_t>(ctx.max_texels(16));
  // Planes per binding: all D if a range of min(P, 1024) pixels fits with them, else as many as fit with that
  // range (at least 1).
  const int64_t pmin = std::max<int64_t>(1, std::min<int64_t>({P, 1024, lim}));
  const int64_t Dc = (D - 1) * P + pmin <= lim ? D : std::clamp<int64_t>((lim - pmin) / P + 1, 1, D);
  const bool fused = Dc == D;
  if (!fused && D > lim) throw Error(what + ": " + std::to_string(D) + " planes exceed one binding");
  // Boxes over (sample, -, pixel); the bindings of a box: the Dc planes of its pixel range in each sample.
  const int64_t max_pix = detail::kMaxGroups * 64;
  auto fits = [&](const detail::Ext& e) {
    const int64_t planes = (e[0] - 1) * D * P + (Dc - 1) * P + e[2], maps = (e[0] - 1) * P + e[2];
    return planes <= lim && maps <= lim && (fused || maps <= lim4);
  };
  const auto boxes = detail::split_boxes({N, 1, P}, {detail::kMaxGroups, 1, max_pix}, fits, what);
  auto u = [](int64_t v) { return static_cast<uint32_t>(v); };
  auto span_planes = [&](const vk::Tensor& t, const detail::Box& b, int64_t j0, int64_t dc) {
    return detail::span(t, (b.origin[0] * D + j0) * P + b.origin[2],
                        (b.extent[0] - 1) * D * P + (dc - 1) * P + b.extent[2]);
  };
  auto span_map = [&](const vk::Tensor& t, const detail::Box& b) {
    return detail::span(t, b.origin[0] * P + b.origin[2], (b.extent[0] - 1) * P + b.extent[2]);
  };
  auto span_labels = [&](int64_t j0, int64_t dc) {
    return use_labels ? detail::span(*labels, j0, dc) : detail::Span{};
  };
  auto gx = [](const detail::Box& b) { return groups(static_cast<uint64_t>(b.extent[2]), 64); };

  if (fused) {
    const auto& pipe = ctx.pipelines().get({"depth_softmax",
                                            {vk::BindKind::kUniformTexel, vk::BindKind::kUniformTexel,
                                             vk::BindKind::kStorageTexel, vk::BindKind::kStorageTexel},
                                            sizeof(Push),
                                            {probs ? 1u : 0u, depth ? 1u : 0u, use_labels ? 1u : 0u},
                                            0});
    for (const auto& b : boxes) {
      const auto sl = span_planes(logits, b, 0, D);
      const auto sb = use_labels ? span_labels(0, D) : sl;  // aliases the logits when unused
      const auto sp = probs ? span_planes(*probs, b, 0, D) : span_map(*depth, b);
      const auto sd = depth ? span_map(*depth, b) : sp;  // the one written output aliases the other slot
      Push p{u(b.extent[2]), u(D), 0, u(P), u(D * P), u(P), sl.skew, sb.skew, sp.skew, sd.skew};
      rec.dispatch(pipe, {detail::read(sl), detail::read(sb), detail::write(sp), detail::write(sd)}, &p,
                   sizeof p, gx(b), u(b.extent[0]), 1, what);
    }
    return;
  }

  // Chunked: an online softmax over plane chunks with a running (max, sum, label sum) per pixel.
  auto state = vk::Tensor::create(ctx, {N * P * 4}, logits.name() + ".softmax_state");
  rec.keep(state.allocation());
  auto state_region = [&](const detail::Box& b) {
    return state.region((b.origin[0] * P + b.origin[2]) * 4, ((b.extent[0] - 1) * P + b.extent[2]) * 4);
  };
  const int64_t chunks = (D + Dc - 1) / Dc;
  for (int64_t c = 0; c < chunks; ++c) {
    const int64_t j0 = c * Dc, dc = std::min(Dc, D - j0);
    const auto& pipe = ctx.pipelines().get(
        {"depth_softmax_stats",
         {vk::BindKind::kUniformTexel, vk::BindKind::kUniformTexel, vk::BindKind::kStorageTexel},
         sizeof(Push),
         {c == 0 ? 1u : 0u, use_labels ? 1u : 0u, depth ? 1u : 0u},
         0});
    for (const auto& b : boxes) {
      const auto sl = span_planes(logits, b, j0, dc);
      const auto sb = use_labels ? span_labels(j0, dc) : sl;
      Push p{u(b.extent[2]), u(dc), u(j0), u(P), u(D * P), u(P), sl.skew, sb.skew, 0, 0};
      rec.dispatch(
          pipe,
          {detail::read(sl), detail::read(sb), write_texels(state_region(b), VK_FORMAT_R32G32B32A32_SFLOAT)},
          &p, sizeof p, gx(b), u(b.extent[0]), 1, what + " stats");
    }
  }
  const int64_t passes = probs ? chunks : 1;
  for (int64_t c = 0; c < passes; ++c) {
    const int64_t j0 = c * Dc, dc = std::min(Dc, D - j0);
    const bool write_depth = depth && c == 0;
    const auto& pipe = ctx.pipelines().get({"depth_softmax_apply",
                                            {vk::BindKind::kUniformTexel, vk::BindKind::kUniformTexel,
                                             vk::BindKind::kStorageTexel, vk::BindKind::kStorageTexel},
                                            sizeof(Push),
                                            {probs ? 1u : 0u, write_depth ? 1u : 0u},
                                            0});
    for (const auto& b : boxes) {
      const auto sl = span_planes(logits, b, j0, dc);
      const auto sp = probs ? span_planes(*probs, b, j0, dc) : span_map(*depth, b);
      const auto sd = write_depth ? span_map(*depth, b) : sp;
      Push p{u(b.extent[2]), u(dc), u(j0), u(P), u(D * P), u(P), sl.skew, 0, sp.skew, sd.skew};
      rec.dispatch(pipe,
                   {detail::read(sl), read_texels(state_region(b), VK_FORMAT_R32G32B32A32_SFLOAT),
                    detail::write(sp), detail::write(sd)},
                   &p, sizeof p, gx(b), u(b.extent[0]), 1, what + " apply");
    }
  }
}

}  // namespace snvc::ops
