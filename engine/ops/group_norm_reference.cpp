// CPU reference for ops/group_norm: two passes over each group in double (mean, then the biased variance).
#include <cmath>

#include "snvc/error.hpp"
#include "snvc/ops/group_norm.hpp"

namespace snvc::ops {

std::vector<float> group_norm_reference(const GroupNormParams& p, const std::vector<float>& gamma,
                                        const std::vector<float>& beta, const std::vector<float>& in,
                                        const vk::Shape& shape) {
  p.validate();
  if (shape.size() < 2 || shape[1] != p.channels || static_cast<int64_t>(in.size()) != vk::numel(shape))
    throw Error("group_norm_reference: bad input shape " + vk::shape_str(shape));
  const int64_t N = shape[0], C = p.channels, G = p.groups, Cg = C / G, S = vk::numel(shape) / (N * C);
  const int64_t M = Cg * S;
  std::vector<float> out(in.size());
  for (int64_t n = 0; n < N; ++n)
    for (int64_t g = 0; g < G; ++g) {
      const int64_t base = (n * C + g * Cg) * S;
      double mean = 0, var = 0;
      for (int64_t i = 0; i < M; ++i) mean += in[base + i];
      mean /= static_cast<double>(M);
      for (int64_t i = 0; i < M; ++i) var += (in[base + i] - mean) * (in[base + i] - mean);
      var /= static_cast<double>(M);
      const double rstd = 1.0 / std::sqrt(var + p.eps);
      for (int64_t j = 0; j < Cg; ++j) {
        const int64_t c = g * Cg + j;
        const double ga = gamma.empty() ? 1.0 : gamma[c], be = beta.empty() ? 0.0 : beta[c];
        for (int64_t i = 0; i < S; ++i) {
          double y = (in[base + j * S + i] - mean) * rstd * ga + be;
          if (p.act == Activation::kRelu && y < 0) y = 0;
          out[base + j * S + i] = static_cast<float>(y);
        }
      }
    }
  return out;
}

}  // namespace snvc::ops
