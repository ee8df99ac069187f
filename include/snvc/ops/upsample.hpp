// Nearest upsampling of a 2D map [N, C, H, W] -> [N, C, H*f, W*f] by f = 2^k (the HRNet fuse), optionally
// fused with a residual add and an activation: out = act(up(x) + r).
#pragma once
#include <cstdint>
#include <vector>

#include "snvc/ops/common.hpp"

namespace snvc::ops {

void upsample_nearest(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& in, const vk::Tensor& out,
                      int factor, const vk::Tensor* residual = nullptr, Activation act = Activation::kNone);
std::vector<float> upsample_nearest_reference(const std::vector<float>& in, const vk::Shape& in_shape,
                                              int factor, const std::vector<float>* residual = nullptr,
                                              Activation act = Activation::kNone);

}  // namespace snvc::ops
