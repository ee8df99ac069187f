#include "snvc/ops/transpose.hpp"

#include "snvc/error.hpp"
#include "split.hpp"

namespace snvc::ops {

namespace {
struct Push {
  uint32_t e2, si0, Wi, so0, so1, ki, ko;
};
}  // namespace

vk::Shape transpose_last2_shape(const vk::Shape& in) {
  if (in.size() < 2) throw Error("transpose_last2: shape " + vk::shape_str(in) + " has fewer than 2 axes");
  vk::Shape out = in;
  std::swap(out[out.size() - 1], out[out.size() - 2]);
  return out;
}

void transpose_last2(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& in, const vk::Tensor& out) {
  const std::string what = "transpose_last2(" + in.name() + " -> " + out.name() + ")";
  expect_shape(out, transpose_last2_shape(in.shape()), what + " output");
  const int64_t H = in.dim(-2), W = in.dim(-1), Q = in.numel() / (H * W);
  const int64_t lim = detail::span_limit(ctx);
  // A box (q, w, h) of the output reads input rows h, columns w.
  auto in_span = [&](const detail::Ext& e) { return (e[0] - 1) * H * W + (e[2] - 1) * W + e[1]; };
  auto out_span = [&](const detail::Ext& e) { return detail::box_span(e, W * H, H); };
  const auto boxes = detail::split_boxes(
      {Q, W, H}, {detail::kMaxGroups, detail::kMaxGroups, detail::kMaxGroups * 256},
      [&](const detail::Ext& e) { return in_span(e) <= lim && out_span(e) <= lim; }, what);
  const auto& pipe = ctx.pipelines().get(
      {"transpose", {vk::BindKind::kUniformTexel, vk::BindKind::kStorageTexel}, sizeof(Push), {}, 0});
  auto u = [](int64_t v) { return static_cast<uint32_t>(v); };
  for (const auto& b : boxes) {
    const auto& o = b.origin;
    const auto& e = b.extent;
    const auto si = detail::span(in, o[0] * H * W + o[2] * W + o[1], in_span(e));
    const auto so = detail::span(out, (o[0] * W + o[1]) * H + o[2], out_span(e));
    Push p{u(e[2]), u(H * W), u(W), u(W * H), u(H), si.skew, so.skew};
    rec.dispatch(pipe, {detail::read(si), detail::write(so)}, &p, sizeof p,
                 groups(static_cast<uint64_t>(e[2]), 256), u(e[1]), u(e[0]), what);
  }
}

}  // namespace snvc::ops
