#include "snvc/model/weights.hpp"

#include <cmath>

#include "snvc/error.hpp"

namespace snvc::model {

namespace {

std::string shape_text(const std::vector<int64_t>& s) {
  std::string out = "[";
  for (size_t i = 0; i < s.size(); ++i) out += (i ? ", " : "") + std::to_string(s[i]);
  return out + "]";
}

}  // namespace

std::vector<int64_t> conv_weight_shape(const ops::ConvParams& p) {
  std::vector<int64_t> s = p.transposed ? std::vector<int64_t>{p.cin, p.cout} : std::vector<int64_t>{p.cout, p.cin};
  for (int a = p.dims == 3 ? 0 : 1; a < 3; ++a) s.push_back(p.kernel[a]);
  return s;
}

namespace {

// Deterministic values for a synthesised parameter, from its name and the seed.
std::vector<float> synthesise(const std::string& name, const std::vector<int64_t>& shape, uint32_t seed) {
  int64_t n = 1;
  for (auto d : shape) n *= d;
  std::vector<float> v(static_cast<size_t>(n), 0.0f);
  auto ends_with = [&](const char* s) {
    const std::string e(s);
    return name.size() >= e.size() && name.compare(name.size() - e.size(), e.size(), e) == 0;
  };
  if (ends_with("running_var")) std::fill(v.begin(), v.end(), 1.0f);
  if (shape.size() == 1) {
    // BatchNorm gamma is the 1-D "weight"; every other 1-D tensor (beta, mean, bias) stays 0.
    if (ends_with(".weight")) std::fill(v.begin(), v.end(), 1.0f);
    return v;
  }
  int64_t fan_in = 1;
  for (size_t i = 1; i < shape.size(); ++i) fan_in *= shape[i];
  const double a = std::sqrt(3.0 / static_cast<double>(fan_in));
  uint64_t h = seed * 0x9e3779b97f4a7c15ull;
  for (char c : name) h = (h ^ static_cast<unsigned char>(c)) * 0x100000001b3ull;
  for (auto& x : v) {
    h ^= h >> 33, h *= 0xff51afd7ed558ccdull, h ^= h >> 33;
    x = static_cast<float>(a * (2.0 * static_cast<double>(h >> 11) / 9007199254740992.0 - 1.0));
  }
  return v;
}

}  // namespace

std::vector<float> WeightReader::take(const std::string& name, const std::vector<int64_t>& shape) {
  if (!st_) {
    if (!used_.insert(name).second) throw Error("weights: tensor '" + name + "' used twice");
    return synthesise(name, shape, seed_);
  }
  if (!st_->has(name)) throw Error(st_->path() + ": missing tensor '" + name + "' (expected shape " + shape_text(shape) + ")");
  const auto& info = st_->info(name);
  if (info.shape != shape)
    throw Error(st_->path() + ": tensor '" + name + "' has shape " + shape_text(info.shape) + ", the config expects " +
                shape_text(shape));
  if (!used_.insert(name).second) throw Error("weights: tensor '" + name + "' used twice");
  return st_->floats(name);
}

void WeightReader::skip(const std::string& name, const std::vector<int64_t>& shape) {
  if (!st_) return;
  if (!st_->has(name)) throw Error(st_->path() + ": missing tensor '" + name + "' (expected shape " + shape_text(shape) + ")");
  if (st_->info(name).shape != shape)
    throw Error(st_->path() + ": tensor '" + name + "' has shape " + shape_text(st_->info(name).shape) +
                ", the config expects " + shape_text(shape));
  st_->floats(name);  // still rejects NaN
  used_.insert(name);
}

ops::ConvWeights WeightReader::conv_plain(const std::string& conv_key, const ops::ConvParams& p,
                                          const std::string& bias_key) {
  ops::ConvWeights w;
  w.weight = take(conv_key, conv_weight_shape(p));
  if (!bias_key.empty()) w.bias = take(bias_key, {p.cout});
  return w;
}

ops::ConvWeights WeightReader::conv_bn(const std::string& conv_key, const std::string& bn, const ops::ConvParams& p) {
  ops::ConvWeights w = conv_plain(conv_key, p);
  const auto gamma = take(bn + "weight", {p.cout});
  const auto beta = take(bn + "bias", {p.cout});
  const auto mean = take(bn + "running_mean", {p.cout});
  const auto var = take(bn + "running_var", {p.cout});
  if (st_ && st_->has(bn + "num_batches_tracked")) used_.insert(bn + "num_batches_tracked");
  w.scale.resize(static_cast<size_t>(p.cout));
  w.shift.resize(static_cast<size_t>(p.cout));
  for (int c = 0; c < p.cout; ++c) {
    if (var[c] < 0) throw Error((st_ ? st_->path() : std::string("synthesised")) +  + ": tensor '" + bn + "running_var' is negative at channel " + std::to_string(c));
    const double s = gamma[c] / std::sqrt(static_cast<double>(var[c]) + 1e-5);
    w.scale[c] = static_cast<float>(s);
    w.shift[c] = static_cast<float>(beta[c] - mean[c] * s);
  }
  return w;
}

std::pair<std::vector<float>, std::vector<float>> WeightReader::norm_affine(const std::string& prefix, int channels) {
  return {take(prefix + "weight", {channels}), take(prefix + "bias", {channels})};
}

void WeightReader::expect_all_used() const {
  if (!st_) return;
  for (const auto& [name, info] : st_->tensors())
    if (!used_.count(name) && name.find("num_batches_tracked") == std::string::npos)
      throw Error(st_->path() + ": tensor '" + name + "' is not part of this model (config mismatch or an optional head "
                  "snvc does not run)");
}

}  // namespace snvc::model
