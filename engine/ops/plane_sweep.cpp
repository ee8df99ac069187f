#include "snvc/ops/plane_sweep.hpp"

#include "snvc/error.hpp"
#include "split.hpp"

namespace snvc::ops {

namespace {
struct Push {
  uint32_t W, HW, kc, in_n, out_c, out_n, D, ki, ks, ko;
};
}  // namespace

void plane_sweep(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& left, const vk::Tensor& right,
                 const vk::Tensor& shifts, const vk::Tensor& out) {
  const std::string what =
      "plane_sweep(" + left.name() + ", " + right.name() + ", " + shifts.name() + " -> " + out.name() + ")";
  if (left.rank() != 4)
    throw Error(what + ": left features have shape " + vk::shape_str(left.shape()) +
                ", expected [N, C, H, W]");
  expect_shape(right, left.shape(), what + " right features");
  const int64_t N = left.dim(0), C = left.dim(1), H = left.dim(2), W = left.dim(3), HW = H * W;
  if (shifts.rank() != 2 || shifts.dim(0) != N)
    throw Error(what + ": shifts have shape " + vk::shape_str(shifts.shape()) + ", expected [" +
                std::to_string(N) + ", D]");
  const int64_t D = shifts.dim(1);
  expect_shape(out, {N, 2 * C, D, H, W}, what + " output");
  if (HW > detail::kMaxGroups * 64)
    throw Error(what + ": a feature plane of " + std::to_string(HW) + " pixels exceeds the dispatch limit (" +
                std::to_string(detail::kMaxGroups * 64) + ")");
  const int64_t lim = detail::span_limit(ctx);
  // Index space per half: (sample, channel, plane); each element is one H*W plane of the output.
  auto out_span = [&](const detail::Ext& e) { return ((e[0] - 1) * 2 * C * D + (e[1] - 1) * D + e[2]) * HW; };
  auto in_span = [&](const detail::Ext& e) { return ((e[0] - 1) * C + e[1]) * HW; };
  auto shift_span = [&](const detail::Ext& e) { return (e[0] - 1) * D + e[2]; };
  auto fits = [&](const detail::Ext& e) {
    return out_span(e) <= lim && in_span(e) <= lim && shift_span(e) <= lim;
  };
  const auto boxes =
      detail::split_boxes({N, C, D}, {detail::kMaxGroups, detail::kMaxGroups, 1 << 20}, fits,
                          what + " (one " + std::to_string(H) + "x" + std::to_string(W) + " plane)");
  auto u = [](int64_t v) { return static_cast<uint32_t>(v); };
  for (uint32_t half = 0; half < 2; ++half) {
    const auto& pipe = ctx.pipelines().get(
        {"plane_sweep",
         {vk::BindKind::kUniformTexel, vk::BindKind::kUniformTexel, vk::BindKind::kStorageTexel},
         sizeof(Push),
         {half},
         0});
    const vk::Tensor& in = half ? right : left;
    for (const auto& b : boxes) {
      const auto& o = b.origin;
      const auto& e = b.extent;
      const auto si = detail::span(in, (o[0] * C + o[1]) * HW, in_span(e));
      const auto ss = detail::span(shifts, o[0] * D + o[2], shift_span(e));
      const auto so = detail::span(out, ((o[0] * 2 * C + half * C + o[1]) * D + o[2]) * HW, out_span(e));
      Push p{u(W), u(HW), u(e[2]), u(C * HW), u(D * HW), u(2 * C * D * HW), u(D), si.skew, ss.skew, so.skew};
      rec.dispatch(pipe, {detail::read(si), detail::read(ss), detail::write(so)}, &p, sizeof p,
                   groups(static_cast<uint64_t>(HW), 64), u(e[1]), u(e[0]), what);
    }
  }
}

}  // namespace snvc::ops
