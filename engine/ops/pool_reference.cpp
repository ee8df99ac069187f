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

}  // namespace snvc::ops
