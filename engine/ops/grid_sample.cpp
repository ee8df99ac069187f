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

void grid_sample_packed(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& feat_left, const vk::Tensor& feat_right,
                        const vk::Tensor& grid_left, const vk::Tensor& grid_right, const std::array<int64_t, 3>& voxel,
                        const vk::Tensor& out, const PackedLayout& L, bool align_corners) {
  const std::string what = "grid_sample_packed(" + feat_left.name() + " -> " + out.name() + ")";
  if (feat_left.rank() != 4 || feat_left.shape() != feat_right.shape())
    throw Error(what + ": feature maps must both be [N, C, H, W], got " + vk::shape_str(feat_left.shape()) + " and " +
                vk::shape_str(feat_right.shape()));
  const int64_t N = feat_left.dim(0), C = feat_left.dim(1), Hf = feat_left.dim(2), Wf = feat_left.dim(3);
  const int64_t P = voxel[0] * voxel[1] * voxel[2];
  if (C % 4 != 0) throw Error(what + ": channels per view (" + std::to_string(C) + ") must be a multiple of 4");
  expect_shape(grid_left, {N, P, 2}, what + " left grid");
  expect_shape(grid_right, {N, P, 2}, what + " right grid");
  if (L.c4 != static_cast<uint32_t>(2 * C / 4)) throw Error(what + ": layout has the wrong channel blocks");
  if (L.slab_major) throw Error(what + ": writes channel-major packed layouts only (this one is slab-major)");
  for (int a = 0; a < 3; ++a)
    if (L.ext[a] < L.pad[a] + voxel[a]) throw Error(what + ": layout does not hold the voxel");
  expect_shape(out, L.shape(N), what + " output");
  const uint64_t tpn = L.texels_per_n();
  const uint64_t per_lim1 = ctx.max_texels(4) / static_cast<uint64_t>(std::max(C * Hf * Wf, P * 2));
  const int64_t fit = static_cast<int64_t>(std::min(per_lim1, ctx.max_texels(16) / tpn));
  if (fit < 1) throw Error(what + ": one sample exceeds the device's texel-buffer limit");
  const int64_t fn = C * Hf * Wf;
  const int64_t per = aligned_samples(fit, N, {fn, P * 2}, what);
  const auto& pipe = ctx.pipelines().get(
      {"grid_sample_packed",
       {vk::BindKind::kUniformTexel, vk::BindKind::kUniformTexel, vk::BindKind::kUniformTexel,
        vk::BindKind::kUniformTexel, vk::BindKind::kStorageTexel},
       13 * 4,
       {align_corners ? 1u : 0u},
       0});
  auto u = [](int64_t v) { return static_cast<uint32_t>(v); };
  const uint32_t push[13] = {u(C), L.c4, u(Hf), u(Wf), u(voxel[0]), u(voxel[1]), u(voxel[2]),
                             L.ext[0], L.ext[1], L.ext[2], L.pad[0], L.pad[1], L.pad[2]};
  for (int64_t n0 = 0; n0 < N; n0 += per) {
    const int64_t cnt = std::min(per, N - n0);
    rec.dispatch(pipe,
                 {read_texels(feat_left.region(n0 * fn, cnt * fn)), read_texels(feat_right.region(n0 * fn, cnt * fn)),
                  read_texels(grid_left.region(n0 * P * 2, cnt * P * 2)),
                  read_texels(grid_right.region(n0 * P * 2, cnt * P * 2)),
                  write_texels(out.region(n0 * static_cast<int64_t>(tpn) * 4, cnt * static_cast<int64_t>(tpn) * 4),
                               VK_FORMAT_R32G32B32A32_SFLOAT)},
                 push, sizeof push, groups(static_cast<uint64_t>(L.ext[1]) * L.ext[2], 64), L.ext[0],
                 u(cnt * L.c4), what);
  }
}

}  // namespace snvc::ops
