#include "snvc/ops/group_norm.hpp"

#include <algorithm>

#include "snvc/error.hpp"
#include "split.hpp"

namespace snvc::ops {

namespace {

constexpr int64_t kLanes = 64;            // invocations per stats workgroup = slots per part
constexpr int64_t kPartElements = 32768;  // elements per part (512 per invocation)

struct StatsPush {
  uint32_t M, chunk, P, p0, kx, kp;
};
struct FinalizePush {
  uint32_t e2, g0, G, Cg, C, P;
  float eps;
  uint32_t kp, ka, kt;
};
struct ApplyPush {
  uint32_t e2, S, kx, kt, ko;
};

}  // namespace

void GroupNormParams::validate() const {
  if (channels <= 0) throw Error("group_norm: channels must be positive");
  if (groups <= 0 || channels % groups != 0)
    throw Error("group_norm: " + std::to_string(channels) + " channels do not split into " +
                std::to_string(groups) + " groups");
  if (!(eps > 0)) throw Error("group_norm: eps must be positive");
  if (act != Activation::kNone && act != Activation::kRelu) throw Error("group_norm: only ReLU can be fused");
}

GroupNorm::GroupNorm(vk::Context& ctx, const GroupNormParams& p, const std::vector<float>& gamma,
                     const std::vector<float>& beta, const std::string& name)
    : ctx_(ctx), p_(p), name_(name) {
  p.validate();
  const size_t C = static_cast<size_t>(p.channels);
  if (gamma.size() != beta.size() || (!gamma.empty() && gamma.size() != C))
    throw Error(name + ": gamma and beta must have " + std::to_string(C) + " values each (or both be empty)");
  std::vector<float> ab(2 * C, 0.0f);
  for (size_t c = 0; c < C; ++c) {
    ab[c] = gamma.empty() ? 1.0f : gamma[c];
    ab[C + c] = beta.empty() ? 0.0f : beta[c];
  }
  affine_ = vk::Tensor::create(ctx, {static_cast<int64_t>(2 * C)}, name + ".affine", vk::PoolKind::kWeights);
  affine_.upload(ctx, ab);
}

void GroupNorm::record(vk::Recorder& rec, const vk::Tensor& in, const vk::Tensor& out) const {
  if (in.rank() < 2 || in.dim(1) != p_.channels)
    throw Error(name_ + ": input '" + in.name() + "' has shape " + vk::shape_str(in.shape()) +
                ", expected [N, " + std::to_string(p_.channels) + ", ...]");
  expect_shape(out, in.shape(), name_ + " output");
  auto u = [](int64_t v) { return static_cast<uint32_t>(v); };
  const int64_t N = in.dim(0), C = p_.channels, G = p_.groups, Cg = C / G, S = in.numel() / (N * C);
  const int64_t M = Cg * S, NG = N * G, lim = detail::span_limit(ctx_);
  const int64_t chunk = std::min(kPartElements, lim), P = (M + chunk - 1) / chunk;
  const int64_t slots = P * kLanes * 3;  // floats of partial statistics per group
  if (slots > lim || 2 * C > lim)
    throw Error(name_ + ": a group of " + std::to_string(M) +
                " elements needs more partial statistics than one "
                "binding holds");
  if (M > 0xffffffffLL) throw Error(name_ + ": groups above 2^32 elements are not supported");

  vk::Tensor part = vk::Tensor::create(ctx_, {NG * slots}, name_ + ".partial_stats");
  vk::Tensor table = vk::Tensor::create(ctx_, {N * C * 3}, name_ + ".scale_mean_shift");
  rec.keep(part.allocation());
  rec.keep(table.allocation());

  // Pass 1: boxes of (groups, parts).
  const auto& stats = ctx_.pipelines().get({"group_norm_stats",
                                            {vk::BindKind::kUniformTexel, vk::BindKind::kStorageTexel},
                                            sizeof(StatsPush),
                                            {},
                                            0});
  auto x_span = [&](const detail::Ext& e) { return (e[0] - 1) * M + (e[1] < P ? e[1] * chunk : M); };
  auto p_span = [&](const detail::Ext& e) { return (e[0] * P - P + e[1]) * kLanes * 3; };
  for (const auto& b : detail::split_boxes(
           {NG, P, 1}, {detail::kMaxGroups, detail::kMaxGroups, 1},
           [&](const detail::Ext& e) { return x_span(e) <= lim && p_span(e) <= lim; },
           name_ + " statistics")) {
    const auto& o = b.origin;
    const auto& e = b.extent;
    // A box of a single group ending before the group's last part covers whole parts only.
    const int64_t x_count = (e[0] - 1) * M + std::min(e[1] * chunk, M - o[1] * chunk);
    const auto sx = detail::span(in, o[0] * M + o[1] * chunk, x_count);
    const auto sp = detail::span(part, (o[0] * P + o[1]) * kLanes * 3, p_span(e));
    StatsPush sp_push{u(M), u(chunk), u(P), u(o[1]), sx.skew, sp.skew};
    rec.dispatch(stats, {detail::read(sx), detail::write(sp)}, &sp_push, sizeof sp_push, u(e[1]), 1, u(e[0]),
                 name_ + ".stats");
  }

  // Pass 2: boxes of groups.
  const auto& fin = ctx_.pipelines().get(
      {"group_norm_finalize",
       {vk::BindKind::kUniformTexel, vk::BindKind::kUniformTexel, vk::BindKind::kStorageTexel},
       sizeof(FinalizePush),
       {},
       0});
  const auto sa = detail::span(affine_, 0, 2 * C);
  for (const auto& b : detail::split_boxes(
           {1, 1, NG}, {1, 1, detail::kMaxGroups * 64},
           [&](const detail::Ext& e) { return e[2] * slots <= lim && e[2] * Cg * 3 <= lim; },
           name_ + " finalize")) {
    const int64_t g0 = b.origin[2], e2 = b.extent[2];
    const auto sp = detail::span(part, g0 * slots, e2 * slots);
    const auto st = detail::span(table, g0 * Cg * 3, e2 * Cg * 3);
    FinalizePush fp{u(e2), u(g0), u(G), u(Cg), u(C), u(P), p_.eps, sp.skew, sa.skew, st.skew};
    rec.dispatch(fin, {detail::read(sp), detail::read(sa), detail::write(st)}, &fp, sizeof fp,
                 groups(static_cast<uint64_t>(e2), 64), 1, 1, name_ + ".finalize");
  }

  // Pass 3: boxes of (planes, elements).
  const auto& apply = ctx_.pipelines().get(
      {"group_norm_apply",
       {vk::BindKind::kUniformTexel, vk::BindKind::kUniformTexel, vk::BindKind::kStorageTexel},
       sizeof(ApplyPush),
       {static_cast<uint32_t>(p_.act)},
       0});
  for (const auto& b : detail::split_boxes(
           {N * C, 1, S}, {detail::kMaxGroups, 1, detail::kMaxGroups * 256},
           [&](const detail::Ext& e) { return detail::box_span(e, S, 0) <= lim && 3 * e[0] <= lim; },
           name_)) {
    const auto& o = b.origin;
    const auto& e = b.extent;
    const int64_t first = o[0] * S + o[2], count = detail::box_span(e, S, 0);
    const auto sx = detail::span(in, first, count);
    const auto so = detail::span(out, first, count);
    const auto st = detail::span(table, o[0] * 3, e[0] * 3);
    ApplyPush ap{u(e[2]), u(S), sx.skew, st.skew, so.skew};
    rec.dispatch(apply, {detail::read(sx), detail::read(st), detail::write(so)}, &ap, sizeof ap,
                 groups(static_cast<uint64_t>(e[2]), 256), 1, u(e[0]), name_ + ".apply");
  }
}

}  // namespace snvc::ops
