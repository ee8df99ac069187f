// Softmax over the depth axis and soft-argmax (the depth head of the main-scale network M):
//   logits [N, D, H, W] (or [N, 1, D, H, W], treated as [N, D, H, W]; higher = more likely)
//   probs  [N, D, H, W] (or [N, 1, D, H, W]) = softmax over D, max-subtracted, fp32
//   depth  [N, H, W]    (or [N, 1, H, W])    = sum_j probs[j] * labels[j]   (soft-argmax)
// labels: a device tensor of D values (any shape), or nullptr for labels j = 0..D-1 (the plane index).
// Either output may be nullptr (not both); labels are only read when depth is requested.
// Splitting: pixel ranges (of one or more samples) run as separate dispatches so that every binding stays
// under the device's texel-buffer limit. When even a pixel range's D planes (strided by H*W) exceed one
// binding, D is cut into plane chunks that each fit: a statistics pass per chunk keeps a running (max, sum,
// label sum) per pixel in a scratch tensor (an online softmax: N*H*W*16 bytes, kept alive by the recorder),
// then an apply pass per chunk writes probs and the first writes depth. Everything in one command buffer; no
// host round trip.
#pragma once
#include <vector>

#include "snvc/ops/common.hpp"

namespace snvc::ops {

void depth_softmax(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& logits, const vk::Tensor* probs,
                   const vk::Tensor* depth, const vk::Tensor* labels);
// Returns probs (in double, rounded to fp32); writes the depth map to *depth when depth is not nullptr.
std::vector<float> depth_softmax_reference(const std::vector<float>& logits, const vk::Shape& shape,
                                           std::vector<float>* depth, const std::vector<float>* labels);

}  // namespace snvc::ops
