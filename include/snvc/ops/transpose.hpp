// Transpose of the last two axes: [N, C, H, W] -> [N, C, W, H] (any rank >= 2; the BEV head's permute(0, 1,
// 3, 2)).
#pragma once
#include <vector>

#include "snvc/ops/common.hpp"

namespace snvc::ops {

vk::Shape transpose_last2_shape(const vk::Shape& in);
void transpose_last2(vk::Context& ctx, vk::Recorder& rec, const vk::Tensor& in, const vk::Tensor& out);
std::vector<float> transpose_last2_reference(const std::vector<float>& in, const vk::Shape& in_shape);

}  // namespace snvc::ops
