// Reads the parameters of a network from a safetensors file by their official names, checking every shape
// against what the config implies, and folds BatchNorm into the preceding convolution:
//   scale = gamma / sqrt(running_var + 1e-5), shift = beta - running_mean * scale  (per output channel)
// Every tensor in the file must be used (or declared unused) exactly once; the first surplus is an error by name.
#pragma once
#include <cstdint>
#include <set>
#include <string>
#include <vector>

#include "snvc/model/safetensors.hpp"
#include "snvc/ops/conv.hpp"

namespace snvc::model {

class WeightReader {
 public:
  explicit WeightReader(const SafeTensors& st) : st_(&st) {}
  // No file: every parameter is synthesised, deterministically from `seed` (benchmarks of a preset): conv weights
  // uniform with variance 1/fan_in, BatchNorm identity (gamma 1, beta 0, mean 0, var 1), biases 0.
  explicit WeightReader(uint32_t seed) : seed_(seed) {}
  // The values of `name`, which must have exactly `shape`.
  std::vector<float> take(const std::string& name, const std::vector<int64_t>& shape);
  // Conv weight `conv_key` ([Cout, Cin, k...] or, transposed, [Cin, Cout, k...]) and the BatchNorm at `bn_prefix`
  // (weight, bias, running_mean, running_var; num_batches_tracked ignored) folded into scale/shift.
  ops::ConvWeights conv_bn(const std::string& conv_key, const std::string& bn_prefix, const ops::ConvParams& p);
  ops::ConvWeights conv_plain(const std::string& conv_key, const ops::ConvParams& p, const std::string& bias_key = "");
  // GroupNorm affine: gamma then beta (`prefix`weight, `prefix`bias).
  std::pair<std::vector<float>, std::vector<float>> norm_affine(const std::string& prefix, int channels);
  // Declares a parameter that the engine does not run (e.g. stage-4 fuse outputs nobody reads): checked, not loaded.
  void skip(const std::string& name, const std::vector<int64_t>& shape);
  // Throws on the first tensor of the file that nothing took.
  void expect_all_used() const;

 private:
  const SafeTensors* st_ = nullptr;
  uint32_t seed_ = 0;
  std::set<std::string> used_;
};

// The weight shape of a conv layer as PyTorch stores it.
std::vector<int64_t> conv_weight_shape(const ops::ConvParams& p);

}  // namespace snvc::model
