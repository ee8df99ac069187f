// GroupNorm over [N, C, ...] (2D NCHW and 3D NCDHW alike), fp32, PyTorch semantics: per sample and group of
// C/G consecutive channels, y = (x - mean) / sqrt(var + eps) * gamma[c] + beta[c] with the biased variance,
// then an optional fused ReLU. Three dispatches (partial statistics, combine + fold with the affine, apply);
// every binding stays under the device's texel-buffer limit (large groups are cut into parts, large tensors
// into boxes).
// Limits (snvc::Error beyond): a group's partial statistics (ceil(M / 32768) * 192 floats, M = C/G * spatial)
// and the affine (2C floats) must fit one binding, and M < 2^32 (on lavapipe the 2^32 bound is the one that bites).
#pragma once
#include <string>
#include <vector>

#include "snvc/ops/common.hpp"

namespace snvc::ops {

struct GroupNormParams {
  int channels = 0;
  int groups = 32;
  float eps = 1e-5f;
  Activation act = Activation::kNone;  // kNone or kRelu
  void validate() const;               // throws snvc::Error naming the bad field
};

class GroupNorm {
 public:
  // gamma, beta: `channels` values each, or both empty (no affine: gamma 1, beta 0).
  GroupNorm(vk::Context& ctx, const GroupNormParams& p, const std::vector<float>& gamma,
            const std::vector<float>& beta, const std::string& name);
  const GroupNormParams& params() const { return p_; }
  // in and out: the same shape [N, channels, ...]; out may be in (in place).
  void record(vk::Recorder& rec, const vk::Tensor& in, const vk::Tensor& out) const;

 private:
  vk::Context& ctx_;
  GroupNormParams p_;
  std::string name_;
  vk::Tensor affine_;  // gamma then beta
};

// CPU reference: plain loops, statistics in double.
std::vector<float> group_norm_reference(const GroupNormParams& p, const std::vector<float>& gamma,
                                        const std::vector<float>& beta, const std::vector<float>& in,
                                        const vk::Shape& shape);

}  // namespace snvc::ops
