// CPU reference for ops/depth_softmax: plain loops in double.
#include <algorithm>
#include <cmath>

#include "snvc/error.hpp"
#include "snvc/ops/depth_softmax.hpp"

namespace snvc::ops {

std::vector<float> depth_softmax_reference(const std::vector<float>& logits, const vk::Shape& s,
                                           std::vector<float>* depth, const std::vector<float>* labels) {
  if (!(s.size() == 4 || (s.size() == 5 && s[1] == 1)))
    throw Error("depth_softmax_reference: shape " + vk::shape_str(s) +
                " is not [N, D, H, W] or [N, 1, D, H, W]");
  if (static_cast<int64_t>(logits.size()) != vk::numel(s))
    throw Error("depth_softmax_reference: size mismatch");
  const int64_t N = s[0], D = s[s.size() - 3], P = s[s.size() - 2] * s.back();
  if (labels && static_cast<int64_t>(labels->size()) != D)
    throw Error("depth_softmax_reference: " + std::to_string(labels->size()) + " labels for " +
                std::to_string(D) + " planes");
  std::vector<float> probs(logits.size());
  if (depth) depth->assign(static_cast<size_t>(N * P), 0.0f);
  std::vector<double> e(static_cast<size_t>(D));
  for (int64_t n = 0; n < N; ++n)
    for (int64_t p = 0; p < P; ++p) {
      auto at = [&](int64_t j) { return static_cast<size_t>((n * D + j) * P + p); };
      double m = logits[at(0)];
      for (int64_t j = 1; j < D; ++j) m = std::max(m, static_cast<double>(logits[at(j)]));
      double sum = 0;
      for (int64_t j = 0; j < D; ++j) sum += e[static_cast<size_t>(j)] = std::exp(logits[at(j)] - m);
      double d = 0;
      for (int64_t j = 0; j < D; ++j) {
        const double pr = e[static_cast<size_t>(j)] / sum;
        probs[at(j)] = static_cast<float>(pr);
        d += pr * (labels ? static_cast<double>((*labels)[static_cast<size_t>(j)]) : static_cast<double>(j));
      }
      if (depth) (*depth)[static_cast<size_t>(n * P + p)] = static_cast<float>(d);
    }
  return probs;
}

}  // namespace snvc::ops
