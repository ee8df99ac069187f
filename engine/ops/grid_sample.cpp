#include "snvc/ops/grid_sample.hpp"

#include "snvc/error.hpp"
#include "split.hpp"

namespace snvc::ops {

namespace {
struct Push {
  uint32_t Hf, Wf, P, pc, cc, feat_n, out_n, kf, kg, ko;
};
}  // namespace

void grid_sample(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& feat, const vk::Tensor& grid,
                 const vk::Tensor& out, bool align_corners, int64_t c0) {
  const std::string what = "grid_sample(" + feat.name() + ", " + grid.name() + " -> " + out.name() + ")";
  if (feat.rank() != 4)
    throw Error(what + ": feature map has shape " + vk::shape_str(feat.shape()) + ", expected [N, C, H, W]");
  const int64_t N = feat.dim(0), C = feat.dim(1), Hf = feat.dim(2), Wf = feat.dim(3);
  if (grid.rank() < 3 || grid.dim(0) != N || grid.dim(-1) != 2)
    throw Error(what + ": grid has shape " + vk::shape_str(grid.shape()) + ", expected [" +
                std::to_string(N) + ", P, 2]");
  const int64_t P = grid.numel() / (N * 2);
  if (out.rank() < 3 || out.dim(0) != N || out.numel() / (N * out.dim(1)) != P)
    throw Error(what + ": output has shape " + vk::shape_str(out.shape()) + ", expected [" +
                std::to_string(N) + ", Ctot, ...] with " + std::to_string(P) + " voxels per channel");
  const int64_t Ct = out.dim(1);
  if (c0 < 0 || c0 + C > Ct)
    throw Error(what + ": channels [" + std::to_string(c0) + ", " + std::to_string(c0 + C) +
                ") outside the output's " + std::to_string(Ct));
  const int64_t plane = Hf * Wf, lim = detail::span_limit(ctx);
  auto feat_span = [&](const detail::Ext& e) { return (e[0] - 1) * C * plane + e[1] * plane; };
  auto grid_span = [&](const detail::Ext& e) { return ((e[0] - 1) * P + e[2]) * 2; };
  auto out_span = [&](const detail::Ext& e) { return detail::box_span(e, Ct * P, P); };
  auto fits = [&](const detail::Ext& e) {
    return feat_span(e) <= lim && grid_span(e) <= lim && out_span(e) <= lim;
  };
  const auto boxes =
      detail::split_boxes({N, C, P}, {detail::kMaxGroups, 1 << 20, detail::kMaxGroups * 64}, fits, what);
  const auto& pipe = ctx.pipelines().get(
      {"grid_sample",
       {vk::BindKind::kUniformTexel, vk::BindKind::kUniformTexel, vk::BindKind::kStorageTexel},
       sizeof(Push),
       {align_corners ? 1u : 0u},
       0});
  auto u = [](int64_t v) { return static_cast<uint32_t>(v); };
  for (const auto& b : boxes) {
    const auto& o = b.origin;
    const auto& e = b.extent;
    const auto sf = detail::span(feat, (o[0] * C + o[1]) * plane, feat_span(e));
    const auto sg = detail::span(grid, (o[0] * P + o[2]) * 2, grid_span(e));
    const auto so = detail::span(out, (o[0] * Ct + c0 + o[1]) * P + o[2], out_span(e));
    Push p{u(Hf), u(Wf), u(P), u(e[2]), u(e[1]), u(C * plane), u(Ct * P), sf.skew, sg.skew, so.skew};
    rec.dispatch(pipe, {detail::read(sf), detail::read(sg), detail::write(so)}, &p, sizeof p,
                 groups(static_cast<uint64_t>(e[2]), 64), 1, u(e[0]), what);
  }
}

}  // namespace snvc::ops
