// CPU references for ops/eltwise: plain loops.
#include <cmath>

#include "snvc/error.hpp"
#include "snvc/ops/eltwise.hpp"

namespace snvc::ops {

namespace {
float activate(double v, Activation act) {
  if (act == Activation::kRelu) return static_cast<float>(v > 0 ? v : 0);
  if (act == Activation::kSigmoid) return static_cast<float>(1.0 / (1.0 + std::exp(-v)));
  return static_cast<float>(v);
}
}  // namespace

std::vector<float> add_reference(const std::vector<float>& a, const std::vector<float>& b, Activation act) {
  if (a.size() != b.size()) throw Error("add_reference: sizes differ");
  std::vector<float> y(a.size());
  for (size_t i = 0; i < a.size(); ++i) y[i] = activate(static_cast<double>(a[i]) + b[i], act);
  return y;
}

std::vector<float> mul_channel_broadcast_reference(const std::vector<float>& x, const vk::Shape& s,
                                                   const std::vector<float>& g, Activation act) {
  const int64_t N = s[0], C = s[1], S = vk::numel(s) / (N * C);
  if (static_cast<int64_t>(x.size()) != N * C * S || static_cast<int64_t>(g.size()) != N * S)
    throw Error("mul_channel_broadcast_reference: sizes do not match the shape");
  std::vector<float> y(x.size());
  for (int64_t n = 0; n < N; ++n)
    for (int64_t c = 0; c < C; ++c)
      for (int64_t i = 0; i < S; ++i)
        y[(n * C + c) * S + i] = activate(static_cast<double>(x[(n * C + c) * S + i]) * g[n * S + i], act);
  return y;
}

std::vector<float> sigmoid_reference(const std::vector<float>& x) {
  std::vector<float> y(x.size());
  for (size_t i = 0; i < x.size(); ++i) y[i] = activate(x[i], Activation::kSigmoid);
  return y;
}

std::vector<float> relu_reference(const std::vector<float>& x) {
  std::vector<float> y(x.size());
  for (size_t i = 0; i < x.size(); ++i) y[i] = x[i] > 0 ? x[i] : 0.0f;
  return y;
}

std::vector<float> concat_channels_reference(const std::vector<float>& a, const vk::Shape& as,
                                             const std::vector<float>& b, const vk::Shape& bs) {
  const int64_t N = as[0], Ca = as[1], Cb = bs[1], S = vk::numel(as) / (N * Ca);
  if (bs[0] != N || vk::numel(bs) != N * Cb * S) throw Error("concat_channels_reference: shapes differ");
  std::vector<float> y;
  y.reserve(a.size() + b.size());
  for (int64_t n = 0; n < N; ++n) {
    y.insert(y.end(), a.begin() + n * Ca * S, a.begin() + (n + 1) * Ca * S);
    y.insert(y.end(), b.begin() + n * Cb * S, b.begin() + (n + 1) * Cb * S);
  }
  return y;
}

}  // namespace snvc::ops
