#include "snvc/ops/eltwise.hpp"

#include <algorithm>

#include "snvc/error.hpp"
#include "split.hpp"

namespace snvc::ops {

namespace {

enum class Op : uint32_t { kAdd = 0, kMul = 1, kCopy = 2 };

struct Push {
  uint32_t e2, sa0, sa1, sb0, sb1, so0, so1, ka, kb, ko;
};

// A tensor as seen by the box walk: element of box index (i0, i1, i2) = base + i0*s0 + i1*s1 + i2.
struct Operand {
  const vk::Tensor* t = nullptr;
  int64_t base = 0, s0 = 0, s1 = 0;
  int64_t first(const detail::Box& b) const {
    return base + b.origin[0] * s0 + b.origin[1] * s1 + b.origin[2];
  }
  int64_t count(const detail::Box& b) const { return detail::box_span(b.extent, s0, s1); }
};

void run(vk::Context& ctx, vk::Recorder& rec, Op op, Activation act, const detail::Ext& dims,
         const Operand& a, const Operand* b, const Operand& o, const std::string& label) {
  const int64_t lim = detail::span_limit(ctx);
  auto fits = [&](const detail::Ext& e) {
    detail::Box box{{0, 0, 0}, e};
    return a.count(box) <= lim && o.count(box) <= lim && (!b || b->count(box) <= lim);
  };
  const auto boxes = detail::split_boxes(
      dims, {detail::kMaxGroups, detail::kMaxGroups, detail::kMaxGroups * 256}, fits, label);
  const auto& pipe = ctx.pipelines().get(
      {"eltwise",
       {vk::BindKind::kUniformTexel, vk::BindKind::kUniformTexel, vk::BindKind::kStorageTexel},
       sizeof(Push),
       {static_cast<uint32_t>(op), static_cast<uint32_t>(act)},
       0});
  auto u = [](int64_t v) { return static_cast<uint32_t>(v); };
  for (const auto& box : boxes) {
    const auto sa = detail::span(*a.t, a.first(box), a.count(box));
    const auto so = detail::span(*o.t, o.first(box), o.count(box));
    const auto sb = b ? detail::span(*b->t, b->first(box), b->count(box)) : sa;
    const Operand& bb = b ? *b : a;
    Push p{u(box.extent[2]), u(a.s0), u(a.s1), u(bb.s0), u(bb.s1),
           u(o.s0),          u(o.s1), sa.skew, sb.skew,  so.skew};
    rec.dispatch(pipe, {detail::read(sa), detail::read(sb), detail::write(so)}, &p, sizeof p,
                 groups(static_cast<uint64_t>(box.extent[2]), 256), u(box.extent[1]), u(box.extent[0]),
                 label);
  }
}

// The whole tensor as one flat row.
Operand flat(const vk::Tensor& t) { return {&t, 0, 0, 0}; }

}  // namespace

void add(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& a, const vk::Tensor& b, const vk::Tensor& out,
         Activation act) {
  expect_shape(b, a.shape(), "add: second input");
  expect_shape(out, a.shape(), "add: output");
  const Operand oa = flat(a), ob = flat(b), oo = flat(out);
  run(ctx, rec, Op::kAdd, act, {1, 1, a.numel()}, oa, &ob, oo, "add(" + a.name() + ", " + b.name() + ")");
}

void mul_channel_broadcast(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& x, const vk::Tensor& g,
                           const vk::Tensor& out, Activation act) {
  if (x.rank() < 2) throw Error("mul_channel_broadcast: input '" + x.name() + "' needs a channel axis");
  vk::Shape gs = x.shape();
  gs[1] = 1;
  expect_shape(g, gs, "mul_channel_broadcast: gate");
  expect_shape(out, x.shape(), "mul_channel_broadcast: output");
  const int64_t N = x.dim(0), C = x.dim(1), S = x.numel() / (N * C);
  const Operand ox{&x, 0, C * S, S}, og{&g, 0, S, 0}, oo{&out, 0, C * S, S};
  run(ctx, rec, Op::kMul, act, {N, C, S}, ox, &og, oo,
      "mul_channel_broadcast(" + x.name() + ", " + g.name() + ")");
}

void sigmoid(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& x, const vk::Tensor& out) {
  expect_shape(out, x.shape(), "sigmoid: output");
  run(ctx, rec, Op::kCopy, Activation::kSigmoid, {1, 1, x.numel()}, flat(x), nullptr, flat(out),
      "sigmoid(" + x.name() + ")");
}

void relu(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& x, const vk::Tensor& out) {
  expect_shape(out, x.shape(), "relu: output");
  run(ctx, rec, Op::kCopy, Activation::kRelu, {1, 1, x.numel()}, flat(x), nullptr, flat(out),
      "relu(" + x.name() + ")");
}

void copy_into_channels(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& x, const vk::Tensor& out,
                        int64_t c0) {
  const std::string what = "copy_into_channels(" + x.name() + " -> " + out.name() + ")";
  if (x.rank() < 2 || out.rank() != x.rank()) throw Error(what + ": ranks differ or no channel axis");
  vk::Shape s = out.shape();
  s[1] = x.dim(1);
  expect_shape(x, s, what + " input (all but the channel axis must match the output)");
  if (c0 < 0 || c0 + x.dim(1) > out.dim(1))
    throw Error(what + ": channels [" + std::to_string(c0) + ", " + std::to_string(c0 + x.dim(1)) +
                ") outside the output's " + std::to_string(out.dim(1)));
  const int64_t N = x.dim(0), C = x.dim(1), S = x.numel() / (N * C), Co = out.dim(1);
  const Operand ox{&x, 0, C * S, S}, oo{&out, c0 * S, Co * S, S};
  run(ctx, rec, Op::kCopy, Activation::kNone, {N, C, S}, ox, nullptr, oo, what);
}

void concat_channels(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& a, const vk::Tensor& b,
                     const vk::Tensor& out) {
  if (a.rank() < 2) throw Error("concat_channels: input '" + a.name() + "' needs a channel axis");
  vk::Shape s = a.shape();
  s[1] = a.dim(1) + b.dim(1);
  expect_shape(out, s, "concat_channels: output");
  copy_into_channels(ctx, rec, a, out, 0);
  copy_into_channels(ctx, rec, b, out, a.dim(1));
}

}  // namespace snvc::ops
