#include "snvc/ops/grid_sample_3d.hpp"

#include "snvc/error.hpp"
#include "split.hpp"

namespace snvc::ops {

namespace {
struct Push {
  uint32_t D, H, W, P, pc, cc, vol_n, vol_c, out_n, kv, kg, ko, za, zn;
  int32_t lo, hi;
  uint32_t flags;
};

// Planes [za, za + zn) of the volume bound by one dispatch, and the floor(iz) it claims.
struct Slab {
  int64_t za, zn, lo, hi;
  uint32_t flags;  // 1 first, 2 last
};
}  // namespace

void grid_sample_3d(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& vol, const vk::Tensor& grid,
                    const vk::Tensor& out, bool align_corners, int64_t c0) {
  const std::string what = "grid_sample_3d(" + vol.name() + ", " + grid.name() + " -> " + out.name() + ")";
  if (vol.rank() != 5)
    throw Error(what + ": volume has shape " + vk::shape_str(vol.shape()) + ", expected [N, C, D, H, W]");
  const int64_t N = vol.dim(0), C = vol.dim(1), D = vol.dim(2), H = vol.dim(3), W = vol.dim(4);
  if (grid.rank() < 3 || grid.dim(0) != N || grid.dim(-1) != 3)
    throw Error(what + ": grid has shape " + vk::shape_str(grid.shape()) + ", expected [" +
                std::to_string(N) + ", P, 3]");
  const int64_t P = grid.numel() / (N * 3);
  if (out.rank() < 3 || out.dim(0) != N || out.numel() / (N * out.dim(1)) != P)
    throw Error(what + ": output has shape " + vk::shape_str(out.shape()) + ", expected [" +
                std::to_string(N) + ", Ctot, ...] with " + std::to_string(P) + " points per channel");
  const int64_t Ct = out.dim(1);
  if (c0 < 0 || c0 + C > Ct)
    throw Error(what + ": channels [" + std::to_string(c0) + ", " + std::to_string(c0 + C) +
                ") outside the output's " + std::to_string(Ct));
  const int64_t HW = H * W, DHW = D * HW, lim = detail::span_limit(ctx);
  // Slabs along D when one channel of the volume does not fit one binding.
  std::vector<Slab> slabs;
  if (DHW <= lim) {
    slabs.push_back({0, D, 0, D, 3});
  } else {
    const int64_t S = lim / HW;
    if (S < 2)
      throw Error(what + ": two planes of one channel of volume '" + vol.name() + "' (2 x " +
                  std::to_string(H) + " x " + std::to_string(W) +
                  " floats) exceed the device's binding limit of " + std::to_string(lim) + " floats");
    for (int64_t a = 0;; a += S - 1) {
      const uint32_t first = a == 0 ? 1u : 0u;
      if (a + S >= D) {
        slabs.push_back({a, D - a, a, D, first | 2u});
        break;
      }
      slabs.push_back({a, S, a, a + S - 1, first});
    }
  }
  const auto& pipe = ctx.pipelines().get(
      {"grid_sample_3d",
       {vk::BindKind::kUniformTexel, vk::BindKind::kUniformTexel, vk::BindKind::kStorageTexel},
       sizeof(Push),
       {align_corners ? 1u : 0u},
       0});
  auto u = [](int64_t v) { return static_cast<uint32_t>(v); };
  for (const auto& sl : slabs) {
    auto vol_span = [&](const detail::Ext& e) {
      return (e[0] - 1) * C * DHW + (e[1] - 1) * DHW + sl.zn * HW;
    };
    auto grid_span = [&](const detail::Ext& e) { return ((e[0] - 1) * P + e[2]) * 3; };
    auto out_span = [&](const detail::Ext& e) { return detail::box_span(e, Ct * P, P); };
    auto fits = [&](const detail::Ext& e) {
      return vol_span(e) <= lim && grid_span(e) <= lim && out_span(e) <= lim;
    };
    const auto boxes =
        detail::split_boxes({N, C, P}, {detail::kMaxGroups, 1 << 20, detail::kMaxGroups * 64}, fits, what);
    for (const auto& b : boxes) {
      const auto& o = b.origin;
      const auto& e = b.extent;
      const auto sv = detail::span(vol, (o[0] * C + o[1]) * DHW + sl.za * HW, vol_span(e));
      const auto sg = detail::span(grid, (o[0] * P + o[2]) * 3, grid_span(e));
      const auto so = detail::span(out, (o[0] * Ct + c0 + o[1]) * P + o[2], out_span(e));
      Push p{};
      p.D = u(D), p.H = u(H), p.W = u(W), p.P = u(P), p.pc = u(e[2]), p.cc = u(e[1]);
      p.vol_n = u(C * DHW), p.vol_c = u(DHW), p.out_n = u(Ct * P);
      p.kv = sv.skew, p.kg = sg.skew, p.ko = so.skew;
      p.za = u(sl.za), p.zn = u(sl.zn), p.flags = sl.flags;
      p.lo = static_cast<int32_t>(sl.lo), p.hi = static_cast<int32_t>(sl.hi);
      rec.dispatch(pipe, {detail::read(sv), detail::read(sg), detail::write(so)}, &p, sizeof p,
                   groups(static_cast<uint64_t>(e[2]), 64), 1, u(e[0]), what);
    }
  }
}

}  // namespace snvc::ops
