#include "snvc/ops/stereo_cost.hpp"

#include <cmath>

#include "snvc/error.hpp"

namespace snvc::ops {

namespace {
struct Push {
  float p2[12], p3[12];
  float lam0, step;
  uint32_t W, H;
  float min_inside;
  uint32_t second_fixed;
};
}  // namespace

void stereo_cost(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& left, const vk::Tensor& right,
                 const vk::Tensor& points, const vk::Tensor& boxes, const vk::Tensor& cost, const StereoCostGeometry& g) {
  const std::string what = "stereo_cost(" + left.name() + ", " + right.name() + ")";
  if (left.rank() != 2) throw Error(what + ": left image has shape " + vk::shape_str(left.shape()) + ", expected [H, W]");
  expect_shape(right, left.shape(), what + " right image");
  if (points.rank() != 2 || points.dim(1) != 4)
    throw Error(what + ": points have shape " + vk::shape_str(points.shape()) + ", expected [N, 4]");
  if (boxes.rank() != 2 || boxes.dim(1) != 12)
    throw Error(what + ": boxes have shape " + vk::shape_str(boxes.shape()) + ", expected [B, 12]");
  if (g.offsets < 1 || !(g.step > 0) || !std::isfinite(g.lam0))
    throw Error(what + ": needs at least one offset and a positive step");
  expect_shape(cost, {boxes.dim(0), g.offsets}, what + " cost");
  const int64_t H = left.dim(0), W = left.dim(1);
  if (W < 2 || H < 2) throw Error(what + ": images must be at least 2 x 2 pixels");
  const uint64_t lim = ctx.info().max_texel_buffer_elements;
  for (const auto& [t, texels] : {std::pair{&left, left.numel()}, std::pair{&points, points.numel() / 4},
                                  std::pair{&boxes, boxes.numel() / 4}, std::pair{&cost, cost.numel()}})
    if (static_cast<uint64_t>(texels) > lim)
      throw Error(what + ": " + t->name() + " needs " + std::to_string(texels) +
                  " texels, more than the device's texel-buffer limit " + std::to_string(lim));
  if (boxes.dim(0) > 65535 || g.offsets > 65535) throw Error(what + ": more than 65535 boxes or offsets");
  Push p{};
  for (int i = 0; i < 12; ++i) p.p2[i] = static_cast<float>(g.P2[i]), p.p3[i] = static_cast<float>(g.P3[i]);
  p.lam0 = static_cast<float>(g.lam0), p.step = static_cast<float>(g.step);
  p.W = static_cast<uint32_t>(W), p.H = static_cast<uint32_t>(H);
  p.min_inside = static_cast<float>(g.min_inside);
  p.second_fixed = g.second_fixed ? 1u : 0u;
  const auto& pipe = ctx.pipelines().get({"stereo_cost",
                                          {vk::BindKind::kUniformTexel, vk::BindKind::kUniformTexel,
                                           vk::BindKind::kUniformTexel, vk::BindKind::kUniformTexel,
                                           vk::BindKind::kStorageTexel},
                                          sizeof(Push),
                                          {},
                                          0});
  if (boxes.dim(0) == 0) return;
  rec.dispatch(pipe,
               {read_texels(left), read_texels(right), read_texels(points, VK_FORMAT_R32G32B32A32_SFLOAT),
                read_texels(boxes, VK_FORMAT_R32G32B32A32_SFLOAT), write_texels(cost)},
               &p, sizeof p, static_cast<uint32_t>(g.offsets), static_cast<uint32_t>(boxes.dim(0)), 1, what);
}

namespace {

bool bilinear(const std::vector<float>& img, int W, int H, double u, double v, double& g) {
  if (!(u >= 0 && v >= 0 && u < W - 1 && v < H - 1)) return false;
  const int u0 = static_cast<int>(std::floor(u)), v0 = static_cast<int>(std::floor(v));
  const double fu = u - u0, fv = v - v0;
  auto at = [&](int x, int y) { return static_cast<double>(img[static_cast<size_t>(y) * W + x]); };
  g = (at(u0, v0) * (1 - fu) + at(u0 + 1, v0) * fu) * (1 - fv) + (at(u0, v0 + 1) * (1 - fu) + at(u0 + 1, v0 + 1) * fu) * fv;
  return true;
}

}  // namespace

std::vector<float> stereo_cost_reference(const std::vector<float>& left, const std::vector<float>& right, int W, int H,
                                         const std::vector<float>& points, const std::vector<float>& boxes,
                                         const StereoCostGeometry& g) {
  const size_t B = boxes.size() / 12;
  std::vector<float> cost(B * static_cast<size_t>(g.offsets));
  auto proj = [](const std::array<double, 12>& P, const double q[3], double& u, double& v) {
    const double x = P[0] * q[0] + P[1] * q[1] + P[2] * q[2] + P[3];
    const double y = P[4] * q[0] + P[5] * q[1] + P[6] * q[2] + P[7];
    const double w = P[8] * q[0] + P[9] * q[1] + P[10] * q[2] + P[11];
    u = x / w, v = y / w;
  };
  for (size_t b = 0; b < B; ++b) {
    const float* row = &boxes[b * 12];
    const size_t first = static_cast<size_t>(row[0]), count = static_cast<size_t>(row[1]);
    const double u[3] = {row[4], row[5], row[6]}, d[3] = {row[8], row[9], row[10]};
    for (int k = 0; k < g.offsets; ++k) {
      const double lam = g.lam0 + k * g.step;
      double sum = 0;
      size_t inside = 0;
      bool near = false;
      for (size_t i = first; i < first + count; ++i) {
        double q[3], r[3];
        for (int j = 0; j < 3; ++j) {
          q[j] = points[i * 4 + j] + lam * u[j];
          r[j] = (g.second_fixed ? points[i * 4 + j] : q[j]) + d[j];
        }
        if (q[2] < 0.5 || r[2] < 0.5) near = true;
        double ul, vl, ur, vr, a, c;
        proj(g.P2, q, ul, vl);
        proj(g.P3, r, ur, vr);
        if (bilinear(left, W, H, ul, vl, a) && bilinear(right, W, H, ur, vr, c)) sum += std::abs(a - c), ++inside;
      }
      const bool ok = !near && count > 0 && static_cast<double>(inside) >= g.min_inside * static_cast<double>(count);
      cost[b * g.offsets + k] = ok ? static_cast<float>(sum / static_cast<double>(inside)) : -1.0f;
    }
  }
  return cost;
}

}  // namespace snvc::ops
