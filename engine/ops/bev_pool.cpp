#include "snvc/ops/bev_pool.hpp"

#include "snvc/error.hpp"
#include "split.hpp"

namespace snvc::ops {

namespace {
struct Push {
  uint32_t e2, Yp, K, si0, si1, si2, so0, so1, so2, ki, ko;
  float inv_k;
};
}  // namespace

vk::Shape bev_pool_shape(const vk::Shape& in, int k) {
  if (in.size() != 5) throw Error("bev_pool: input has shape " + vk::shape_str(in) + ", expected [N, C, Z, Y, X]");
  if (k < 1 || in[3] % k != 0)
    throw Error("bev_pool: height " + std::to_string(in[3]) + " is not a multiple of the window " + std::to_string(k));
  return {in[0], in[1] * (in[3] / k), in[2], in[4]};
}

void bev_pool(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& in, const vk::Tensor& out, int k) {
  const std::string what = "bev_pool(" + in.name() + " -> " + out.name() + ")";
  expect_shape(out, bev_pool_shape(in.shape(), k), what + " output");
  const int64_t Q = in.dim(0) * in.dim(1), Z = in.dim(2), Y = in.dim(3), X = in.dim(4), Yp = Y / k;
  const int64_t lim = detail::span_limit(ctx);
  // A box (e0 q's, e1 z's, e2 x's) reads every height of its (q, z) rows and writes every pooled height.
  auto in_span = [&](const detail::Ext& e) { return (e[0] - 1) * Z * Y * X + (e[1] - 1) * Y * X + (Y - 1) * X + e[2]; };
  auto out_span = [&](const detail::Ext& e) { return (e[0] - 1) * Yp * Z * X + (Yp - 1) * Z * X + (e[1] - 1) * X + e[2]; };
  const auto boxes = detail::split_boxes(
      {Q, Z, X}, {detail::kMaxGroups, detail::kMaxGroups, detail::kMaxGroups * 64},
      [&](const detail::Ext& e) { return in_span(e) <= lim && out_span(e) <= lim; }, what);
  const auto& pipe =
      ctx.pipelines().get({"bev_pool", {vk::BindKind::kUniformTexel, vk::BindKind::kStorageTexel}, sizeof(Push), {}, 0});
  auto u = [](int64_t v) { return static_cast<uint32_t>(v); };
  for (const auto& b : boxes) {
    const auto& o = b.origin;
    const auto& e = b.extent;
    const auto si = detail::span(in, (o[0] * Z + o[1]) * Y * X + o[2], in_span(e));
    const auto so = detail::span(out, o[0] * Yp * Z * X + o[1] * X + o[2], out_span(e));
    Push p{u(e[2]), u(Yp), u(k), u(Z * Y * X), u(Y * X), u(X), u(Yp * Z * X), u(Z * X), u(X), si.skew, so.skew,
           1.0f / static_cast<float>(k)};
    rec.dispatch(pipe, {detail::read(si), detail::write(so)}, &p, sizeof p, groups(static_cast<uint64_t>(e[2]), 64),
                 u(e[1]), u(e[0]), what);
  }
}

std::vector<float> bev_pool_reference(const std::vector<float>& in, const vk::Shape& s, int k) {
  const vk::Shape os = bev_pool_shape(s, k);
  const int64_t Q = s[0] * s[1], Z = s[2], Y = s[3], X = s[4], Yp = Y / k;
  std::vector<float> out(static_cast<size_t>(vk::numel(os)));
  for (int64_t q = 0; q < Q; ++q)
    for (int64_t yp = 0; yp < Yp; ++yp)
      for (int64_t z = 0; z < Z; ++z)
        for (int64_t x = 0; x < X; ++x) {
          double acc = 0;
          for (int t = 0; t < k; ++t) acc += in[static_cast<size_t>(((q * Z + z) * Y + yp * k + t) * X + x)];
          out[static_cast<size_t>(((q * Yp + yp) * Z + z) * X + x)] = static_cast<float>(acc / k);
        }
  return out;
}

}  // namespace snvc::ops
