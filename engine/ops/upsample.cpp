#include "snvc/ops/upsample.hpp"

#include "snvc/error.hpp"
#include "split.hpp"

namespace snvc::ops {

namespace {
struct Push {
  uint32_t e2, e1, si0, Wi, so0, so1, S, r1, r2, ki, kr, ko;
};
}  // namespace

void upsample_nearest(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& in, const vk::Tensor& out,
                      int factor, const vk::Tensor* residual, Activation act) {
  const std::string what = "upsample_nearest(" + in.name() + " -> " + out.name() + ")";
  if (in.rank() != 4)
    throw Error(what + ": input has shape " + vk::shape_str(in.shape()) + ", expected [N, C, H, W]");
  uint32_t S = 0;
  while ((1 << S) < factor) ++S;
  if (factor < 1 || (1 << S) != factor)
    throw Error(what + ": factor " + std::to_string(factor) + " is not a power of 2");
  const int64_t Q = in.dim(0) * in.dim(1), H = in.dim(2), W = in.dim(3), Ho = H * factor, Wo = W * factor;
  expect_shape(out, {in.dim(0), in.dim(1), Ho, Wo}, what + " output");
  if (residual) expect_shape(*residual, out.shape(), what + " residual");
  const int64_t lim = detail::span_limit(ctx), f = factor;
  // The input rows and columns a box reads, for the worst origin (r1 = r2 = f - 1).
  auto in_span = [&](const detail::Ext& e) {
    return (e[0] - 1) * H * W + (e[1] + f - 2) / f * W + (e[2] + f - 2) / f + 1;
  };
  auto out_span = [&](const detail::Ext& e) { return detail::box_span(e, Ho * Wo, Wo); };
  // A workgroup takes 256 consecutive elements of a box's (y, x) plane (shaders/upsample.comp).
  auto plane_groups = [](const detail::Ext& e) { return (e[1] * e[2] + 255) / 256; };
  const auto boxes = detail::split_boxes(
      {Q, Ho, Wo}, {detail::kMaxGroups, detail::kMaxGroups, detail::kMaxGroups * 256},
      [&](const detail::Ext& e) {
        return in_span(e) <= lim && out_span(e) <= lim && plane_groups(e) <= detail::kMaxGroups;
      },
      what);
  const auto& pipe = ctx.pipelines().get(
      {"upsample",
       {vk::BindKind::kUniformTexel, vk::BindKind::kUniformTexel, vk::BindKind::kStorageTexel},
       sizeof(Push),
       {residual ? 1u : 0u, static_cast<uint32_t>(act)},
       0});
  auto u = [](int64_t v) { return static_cast<uint32_t>(v); };
  for (const auto& b : boxes) {
    const auto& o = b.origin;
    const auto& e = b.extent;
    const int64_t r1 = o[1] % f, r2 = o[2] % f;
    const int64_t in_first = o[0] * H * W + (o[1] / f) * W + o[2] / f;
    const int64_t in_count = (e[0] - 1) * H * W + (r1 + e[1] - 1) / f * W + (r2 + e[2] - 1) / f + 1;
    const auto si = detail::span(in, in_first, in_count);
    const int64_t out_first = (o[0] * Ho + o[1]) * Wo + o[2];
    const auto so = detail::span(out, out_first, out_span(e));
    const auto sr = residual ? detail::span(*residual, out_first, out_span(e)) : si;
    Push p{u(e[2]), u(e[1]), u(H * W), u(W), u(Ho * Wo), u(Wo), S, u(r1), u(r2), si.skew, sr.skew, so.skew};
    rec.dispatch(pipe, {detail::read(si), detail::read(sr), detail::write(so)}, &p, sizeof p,
                 u(plane_groups(e)), u(e[0]), 1, what);
  }
}

}  // namespace snvc::ops
