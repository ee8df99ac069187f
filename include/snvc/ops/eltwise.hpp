// Element-wise ops on fp32 tensors (any rank; NCHW / NCDHW where channels matter), and the channel concat:
//   add:                  out = act(a + b)                      (shapes equal)
//   mul_channel_broadcast: out[n, c, ...] = act(x[n, c, ...] * g[n, 0, ...])   (g has one channel: the
//                         foreground gate F_img * occ)
//   sigmoid, relu:        out = f(x)
//   concat_channels:      out = cat(a, b) along axis 1; copy_into_channels writes x into channels
//                         [c0, c0 + x.C) of a larger out (the rest of out is left untouched)
// out may be the same tensor as an input (in place). Large tensors are split into several dispatches so that
// no binding exceeds the device's texel-buffer limit.
#pragma once
#include <cstdint>
#include <vector>

#include "snvc/ops/common.hpp"

namespace snvc::ops {

void add(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& a, const vk::Tensor& b, const vk::Tensor& out,
         Activation act = Activation::kNone);
void mul_channel_broadcast(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& x, const vk::Tensor& g,
                           const vk::Tensor& out, Activation act = Activation::kNone);
void sigmoid(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& x, const vk::Tensor& out);
void relu(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& x, const vk::Tensor& out);
void concat_channels(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& a, const vk::Tensor& b,
                     const vk::Tensor& out);
void copy_into_channels(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& x, const vk::Tensor& out,
                        int64_t c0);

// CPU references (plain loops; shapes as for the device ops).
std::vector<float> add_reference(const std::vector<float>& a, const std::vector<float>& b,
                                 Activation act = Activation::kNone);
std::vector<float> mul_channel_broadcast_reference(const std::vector<float>& x, const vk::Shape& x_shape,
                                                   const std::vector<float>& g,
                                                   Activation act = Activation::kNone);
std::vector<float> sigmoid_reference(const std::vector<float>& x);
std::vector<float> relu_reference(const std::vector<float>& x);
std::vector<float> concat_channels_reference(const std::vector<float>& a, const vk::Shape& a_shape,
                                             const std::vector<float>& b, const vk::Shape& b_shape);

}  // namespace snvc::ops
