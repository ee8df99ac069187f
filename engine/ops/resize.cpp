#include "snvc/ops/resize.hpp"

#include <algorithm>
#include <cmath>
#include <functional>

#include "snvc/error.hpp"
#include "split.hpp"

namespace snvc::ops {

namespace {

struct Push {
  uint32_t ex, x0, y0, a0;  // box: extent along x, origin (x, y, plane a = q*Do + z)
  uint32_t Do, Di, Hi, Wi, Ho, Wo;
  uint32_t ib, ob;   // element index of the input / output binding's first texel
  float sz, sy, sx;  // per-axis scales
};

float axis_scale(int64_t n_in, int64_t n_out, bool align) {
  if (align) return n_out > 1 ? static_cast<float>(n_in - 1) / static_cast<float>(n_out - 1) : 0.0f;
  return static_cast<float>(n_in) / static_cast<float>(n_out);
}

// Bounds of the source taps an output index d reads along one axis. The shader's fp32 source index is within
// a few ulps of the exact one; a relative margin of 1e-5 covers that (it may add one tap near integer
// sources).
struct AxisBound {
  int64_t n_in = 1, n_out = 1;
  bool align = true;
  double src(int64_t d) const {
    if (align)
      return n_out > 1
                 ? static_cast<double>(d) * static_cast<double>(n_in - 1) / static_cast<double>(n_out - 1)
                 : 0.0;
    return std::max(
        (static_cast<double>(d) + 0.5) * static_cast<double>(n_in) / static_cast<double>(n_out) - 0.5, 0.0);
  }
  static double eps(double s) { return 1e-5 * (s + 1); }
  int64_t clamp(double v) const {
    return std::clamp(static_cast<int64_t>(std::floor(v)), int64_t{0}, n_in - 1);
  }
  int64_t lo(int64_t d) const {
    const double s = src(d);
    return clamp(s - eps(s));
  }
  int64_t hi(int64_t d) const {
    const double s = src(d);
    return clamp(s + eps(s) + 1);
  }
};

struct RBox {
  int64_t a0 = 0, y0 = 0, x0 = 0, ea = 1, ey = 1, ex = 1;
};

}  // namespace

void resize_linear(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& in, const vk::Tensor& out,
                   bool align_corners) {
  const std::string what = "resize_linear(" + in.name() + " -> " + out.name() + ")";
  if ((in.rank() != 4 && in.rank() != 5) || out.rank() != in.rank())
    throw Error(what + ": shapes " + vk::shape_str(in.shape()) + " -> " + vk::shape_str(out.shape()) +
                ", expected [N, C, H, W] -> [N, C, Ho, Wo] or [N, C, D, H, W] -> [N, C, Do, Ho, Wo]");
  if (out.dim(0) != in.dim(0) || out.dim(1) != in.dim(1))
    throw Error(what + ": output " + vk::shape_str(out.shape()) + " changes N or C of " +
                vk::shape_str(in.shape()));
  for (int i = 0; i < in.rank(); ++i)
    if (in.dim(i) < 1 || out.dim(i) < 1) throw Error(what + ": empty tensor");
  const bool d3 = in.rank() == 5;
  const int64_t Q = in.dim(0) * in.dim(1), Di = d3 ? in.dim(2) : 1, Hi = in.dim(-2), Wi = in.dim(-1);
  const int64_t Do = d3 ? out.dim(2) : 1, Ho = out.dim(-2), Wo = out.dim(-1), A = Q * Do;
  if (std::max(in.numel(), out.numel()) >= (int64_t{1} << 32))
    throw Error(what + ": tensors of 2^32 elements or more are not supported (32-bit indices)");
  const AxisBound bz{Di, Do, align_corners}, by{Hi, Ho, align_corners}, bx{Wi, Wo, align_corners};
  // First / last input element a box reads (the taps of its first / last output element: every axis map is
  // monotone and the flat index is lexicographic).
  auto in_lo = [&](int64_t a, int64_t y, int64_t x) {
    const int64_t p = d3 ? a / Do * Di + bz.lo(a % Do) : a;
    return (p * Hi + by.lo(y)) * Wi + bx.lo(x);
  };
  auto in_hi = [&](int64_t a, int64_t y, int64_t x) {
    const int64_t p = d3 ? a / Do * Di + bz.hi(a % Do) : a;
    return (p * Hi + by.hi(y)) * Wi + bx.hi(x);
  };
  auto out_at = [&](int64_t a, int64_t y, int64_t x) { return (a * Ho + y) * Wo + x; };
  auto in_first = [&](const RBox& b) { return in_lo(b.a0, b.y0, b.x0); };
  auto in_count = [&](const RBox& b) {
    return in_hi(b.a0 + b.ea - 1, b.y0 + b.ey - 1, b.x0 + b.ex - 1) - in_first(b) + 1;
  };
  auto out_count = [&](const RBox& b) {
    return out_at(b.a0 + b.ea - 1, b.y0 + b.ey - 1, b.x0 + b.ex - 1) - out_at(b.a0, b.y0, b.x0) + 1;
  };
  const int64_t lim = detail::span_limit(ctx);
  auto fits = [&](const RBox& b) { return in_count(b) <= lim && out_count(b) <= lim; };
  // Boxes: runs of whole planes where one plane fits, else runs of whole rows, else pieces of a row; each the
  // largest that fits from its origin.
  std::vector<RBox> boxes;
  const int64_t gmax = detail::kMaxGroups;
  for (int64_t a = 0; a < A;) {
    if (Ho <= gmax && Wo <= gmax * 256 && fits({a, 0, 0, 1, Ho, Wo})) {
      const int64_t ea = detail::largest(std::min(A - a, gmax), [&](int64_t v) {
        return fits({a, 0, 0, v, Ho, Wo});
      });
      boxes.push_back({a, 0, 0, ea, Ho, Wo});
      a += ea;
      continue;
    }
    for (int64_t y = 0; y < Ho;) {
      if (Wo <= gmax * 256 && fits({a, y, 0, 1, 1, Wo})) {
        const int64_t ey = detail::largest(std::min(Ho - y, gmax), [&](int64_t v) {
          return fits({a, y, 0, 1, v, Wo});
        });
        boxes.push_back({a, y, 0, 1, ey, Wo});
        y += ey;
        continue;
      }
      for (int64_t x = 0; x < Wo;) {
        const int64_t ex = detail::largest(std::min(Wo - x, gmax * 256), [&](int64_t v) {
          return fits({a, y, x, 1, 1, v});
        });
        if (ex == 0)
          throw Error(what + ": not even one output element's taps fit the device's binding limit");
        boxes.push_back({a, y, x, 1, 1, ex});
        x += ex;
      }
      ++y;
    }
    ++a;
  }
  const auto& pipe = ctx.pipelines().get({"resize",
                                          {vk::BindKind::kUniformTexel, vk::BindKind::kStorageTexel},
                                          sizeof(Push),
                                          {align_corners ? 1u : 0u, d3 ? 1u : 0u},
                                          0});
  auto u = [](int64_t v) { return static_cast<uint32_t>(v); };
  const float sz = axis_scale(Di, Do, align_corners), sy = axis_scale(Hi, Ho, align_corners),
              sx = axis_scale(Wi, Wo, align_corners);
  for (const auto& b : boxes) {
    const int64_t f_in = in_first(b), f_out = out_at(b.a0, b.y0, b.x0);
    const auto si = detail::span(in, f_in, in_count(b));
    const auto so = detail::span(out, f_out, out_count(b));
    Push p{u(b.ex),
           u(b.x0),
           u(b.y0),
           u(b.a0),
           u(Do),
           u(Di),
           u(Hi),
           u(Wi),
           u(Ho),
           u(Wo),
           u(f_in - si.skew),
           u(f_out - so.skew),
           sz,
           sy,
           sx};
    rec.dispatch(pipe, {detail::read(si), detail::write(so)}, &p, sizeof p,
                 groups(static_cast<uint64_t>(b.ex), 256), u(b.ey), u(b.ea), what);
  }
}

}  // namespace snvc::ops
