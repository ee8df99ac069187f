#include "snvc/ops/pool.hpp"

#include "snvc/error.hpp"
#include "split.hpp"

namespace snvc::ops {

namespace {
struct Push {
  uint32_t e2, si0, si1, so0, so1, inner, K, ki, ko;
};
}  // namespace

vk::Shape avg_pool_axis_shape(const vk::Shape& in, int axis, int k) {
  const int rank = static_cast<int>(in.size());
  if (axis < 0) axis += rank;
  if (axis < 0 || axis >= rank)
    throw Error("avg_pool_axis: axis out of range for shape " + vk::shape_str(in));
  if (k < 1 || in[axis] < k)
    throw Error("avg_pool_axis: kernel " + std::to_string(k) + " does not fit axis " + std::to_string(axis) +
                " of shape " + vk::shape_str(in));
  vk::Shape out = in;
  out[axis] = in[axis] / k;
  return out;
}

void avg_pool_axis(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& in, const vk::Tensor& out, int axis,
                   int k) {
  const std::string what = "avg_pool_axis(" + in.name() + " -> " + out.name() + ")";
  expect_shape(out, avg_pool_axis_shape(in.shape(), axis, k), what + " output");
  if (axis < 0) axis += in.rank();
  int64_t outer = 1, inner = 1;
  for (int i = 0; i < axis; ++i) outer *= in.dim(i);
  for (int i = axis + 1; i < in.rank(); ++i) inner *= in.dim(i);
  const int64_t A = in.dim(axis), Ao = A / k;
  const int64_t lim = detail::span_limit(ctx);
  auto in_span = [&](const detail::Ext& e) { return (e[0] - 1) * A * inner + (e[1] * k - 1) * inner + e[2]; };
  auto out_span = [&](const detail::Ext& e) { return detail::box_span(e, Ao * inner, inner); };
  const auto boxes = detail::split_boxes(
      {outer, Ao, inner}, {detail::kMaxGroups, detail::kMaxGroups, detail::kMaxGroups * 256},
      [&](const detail::Ext& e) { return in_span(e) <= lim && out_span(e) <= lim; }, what);
  const auto& pipe = ctx.pipelines().get(
      {"pool", {vk::BindKind::kUniformTexel, vk::BindKind::kStorageTexel}, sizeof(Push), {}, 0});
  auto u = [](int64_t v) { return static_cast<uint32_t>(v); };
  for (const auto& b : boxes) {
    const auto& o = b.origin;
    const auto& e = b.extent;
    const auto si = detail::span(in, o[0] * A * inner + o[1] * k * inner + o[2], in_span(e));
    const auto so = detail::span(out, (o[0] * Ao + o[1]) * inner + o[2], out_span(e));
    Push p{u(e[2]), u(A * inner), u(k * inner), u(Ao * inner), u(inner), u(inner), u(k), si.skew, so.skew};
    rec.dispatch(pipe, {detail::read(si), detail::write(so)}, &p, sizeof p,
                 groups(static_cast<uint64_t>(e[2]), 256), u(e[1]), u(e[0]), what);
  }
}

vk::Shape avg_pool2d_shape(const vk::Shape& in, int k) {
  if (in.size() != 4) throw Error("avg_pool2d: input shape " + vk::shape_str(in) + " is not [N, C, H, W]");
  if (k < 1 || k > in[2] || k > in[3])
    throw Error("avg_pool2d: kernel " + std::to_string(k) + " does not fit the " + std::to_string(in[2]) +
                " x " + std::to_string(in[3]) + " map of shape " + vk::shape_str(in) +
                " (need 1 <= k <= H and k <= W)");
  return {in[0], in[1], in[2] / k, in[3] / k};
}

namespace {
struct Push2d {
  uint32_t e1, e2, n, si0, si1, so0, so1, W, K, ki, ko;
};
}  // namespace

void avg_pool2d(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& in, const vk::Tensor& out, int k) {
  const std::string what = "avg_pool2d(" + in.name() + " -> " + out.name() + ", k " + std::to_string(k) + ")";
  vk::Shape os;
  try {
    os = avg_pool2d_shape(in.shape(), k);
  } catch (const Error& e) {
    throw Error(what + ": " + e.what());
  }
  expect_shape(out, os, what + " output");
  const int64_t Q = in.dim(0) * in.dim(1), H = in.dim(2), W = in.dim(3), Ho = os[2], Wo = os[3];
  const int64_t lim = detail::span_limit(ctx), K = k;
  // Box (planes e0, output rows e1, output columns e2) at an origin on the output grid; its input starts at
  // the window of its first output.
  auto in_span = [&](const detail::Ext& e) { return (e[0] - 1) * H * W + (e[1] * K - 1) * W + e[2] * K; };
  auto out_span = [&](const detail::Ext& e) { return detail::box_span(e, Ho * Wo, Wo); };
  if (in_span({1, 1, 1}) > lim)
    throw Error(what + ": one pooling window spans " + std::to_string(in_span({1, 1, 1})) +
                " input elements, more than one binding of this device holds (" + std::to_string(lim) + ")");
  // Every output of a box is one invocation (flat index over the box, 64 per workgroup, <= 65535 workgroups).
  const int64_t max_items = detail::kMaxGroups * 64;
  const auto boxes = detail::split_boxes(
      {Q, Ho, Wo}, {detail::kMaxGroups, detail::kMaxGroups, max_items},
      [&](const detail::Ext& e) {
        return in_span(e) <= lim && out_span(e) <= lim && e[0] * e[1] * e[2] <= max_items;
      },
      what);
  const auto& pipe = ctx.pipelines().get(
      {"pool_2d", {vk::BindKind::kUniformTexel, vk::BindKind::kStorageTexel}, sizeof(Push2d), {}, 0});
  auto u = [](int64_t v) { return static_cast<uint32_t>(v); };
  for (const auto& b : boxes) {
    const auto& o = b.origin;
    const auto& e = b.extent;
    const auto si = detail::span(in, (o[0] * H + o[1] * K) * W + o[2] * K, in_span(e));
    const auto so = detail::span(out, (o[0] * Ho + o[1]) * Wo + o[2], out_span(e));
    const int64_t n = e[0] * e[1] * e[2];
    Push2d p{u(e[1]), u(e[2]), u(n), u(H * W), u(K * W), u(Ho * Wo), u(Wo), u(W), u(K), si.skew, so.skew};
    rec.dispatch(pipe, {detail::read(si), detail::write(so)}, &p, sizeof p,
                 groups(static_cast<uint64_t>(n), 64), 1, 1, what);
  }
}

vk::Tensor bev_view(const vk::Tensor& t) {
  if (t.rank() != 5)
    throw Error("bev_view: tensor '" + t.name() + "' has shape " + vk::shape_str(t.shape()) +
                ", expected [N, C, H, W, L]");
  return t.view({t.dim(0), t.dim(1) * t.dim(2), t.dim(3), t.dim(4)});
}

}  // namespace snvc::ops
