// CPU reference for ops/pool: plain loops, double accumulation.
#include "snvc/error.hpp"
#include "snvc/ops/pool.hpp"

namespace snvc::ops {

std::vector<float> avg_pool_axis_reference(const std::vector<float>& in, const vk::Shape& s, int axis,
                                           int k) {
  const vk::Shape os = avg_pool_axis_shape(s, axis, k);
  if (axis < 0) axis += static_cast<int>(s.size());
  if (static_cast<int64_t>(in.size()) != vk::numel(s)) throw Error("avg_pool_axis_reference: size mismatch");
  int64_t outer = 1, inner = 1;
  for (int i = 0; i < axis; ++i) outer *= s[i];
  for (size_t i = static_cast<size_t>(axis) + 1; i < s.size(); ++i) inner *= s[i];
  const int64_t A = s[axis], Ao = os[axis];
  std::vector<float> out(static_cast<size_t>(vk::numel(os)));
  for (int64_t o = 0; o < outer; ++o)
    for (int64_t a = 0; a < Ao; ++a)
      for (int64_t i = 0; i < inner; ++i) {
        double acc = 0;
        for (int t = 0; t < k; ++t) acc += in[(o * A + a * k + t) * inner + i];
        out[(o * Ao + a) * inner + i] = static_cast<float>(acc / k);
      }
  return out;
}

std::vector<float> avg_pool2d_reference(const std::vector<float>& in, const vk::Shape& s, int k) {
  const vk::Shape os = avg_pool2d_shape(s, k);
  if (static_cast<int64_t>(in.size()) != vk::numel(s)) throw Error("avg_pool2d_reference: size mismatch");
  const int64_t Q = s[0] * s[1], H = s[2], W = s[3], Ho = os[2], Wo = os[3];
  std::vector<float> out(static_cast<size_t>(vk::numel(os)));
  for (int64_t q = 0; q < Q; ++q)
    for (int64_t y = 0; y < Ho; ++y)
      for (int64_t x = 0; x < Wo; ++x) {
        double acc = 0;
        for (int64_t i = 0; i < k; ++i)
          for (int64_t j = 0; j < k; ++j) acc += in[static_cast<size_t>((q * H + y * k + i) * W + x * k + j)];
        out[static_cast<size_t>((q * Ho + y) * Wo + x)] =
            static_cast<float>(acc / (static_cast<double>(k) * k));
      }
  return out;
}

}  // namespace snvc::ops
