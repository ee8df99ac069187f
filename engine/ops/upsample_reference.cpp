// CPU reference for ops/upsample: plain loops.
#include <cmath>

#include "snvc/error.hpp"
#include "snvc/ops/upsample.hpp"

namespace snvc::ops {

std::vector<float> upsample_nearest_reference(const std::vector<float>& in, const vk::Shape& s, int f,
                                              const std::vector<float>* residual, Activation act) {
  if (s.size() != 4 || static_cast<int64_t>(in.size()) != vk::numel(s) || f < 1)
    throw Error("upsample_nearest_reference: bad input");
  const int64_t Q = s[0] * s[1], H = s[2], W = s[3], Ho = H * f, Wo = W * f;
  std::vector<float> out(static_cast<size_t>(Q * Ho * Wo));
  if (residual && residual->size() != out.size()) throw Error("upsample_nearest_reference: residual size");
  for (int64_t q = 0; q < Q; ++q)
    for (int64_t y = 0; y < Ho; ++y)
      for (int64_t x = 0; x < Wo; ++x) {
        const size_t i = static_cast<size_t>((q * Ho + y) * Wo + x);
        double v = in[(q * H + y / f) * W + x / f];
        if (residual) v += (*residual)[i];
        if (act == Activation::kRelu) v = v > 0 ? v : 0;
        if (act == Activation::kSigmoid) v = 1 / (1 + std::exp(-v));
        out[i] = static_cast<float>(v);
      }
  return out;
}

}  // namespace snvc::ops
