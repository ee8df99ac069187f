// CPU reference for ops/transpose: plain loops.
#include "snvc/error.hpp"
#include "snvc/ops/transpose.hpp"

namespace snvc::ops {

std::vector<float> transpose_last2_reference(const std::vector<float>& in, const vk::Shape& s) {
  if (s.size() < 2 || static_cast<int64_t>(in.size()) != vk::numel(s))
    throw Error("transpose_last2_reference: bad input");
  const int64_t H = s[s.size() - 2], W = s[s.size() - 1], Q = vk::numel(s) / (H * W);
  std::vector<float> out(in.size());
  for (int64_t q = 0; q < Q; ++q)
    for (int64_t h = 0; h < H; ++h)
      for (int64_t w = 0; w < W; ++w) out[(q * W + w) * H + h] = in[(q * H + h) * W + w];
  return out;
}

}  // namespace snvc::ops
