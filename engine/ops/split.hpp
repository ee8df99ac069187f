// Internal helpers for ops that must keep every binding under the device's texel-buffer limit
// (ctx.max_texels, which ContextOptions::max_bind_range can lower for tests): R32F bindings of arbitrary
// element ranges (the view starts at a 16-byte boundary and the shader adds a skew), and splitting an op's
// 3-level index space into boxes whose bindings fit.
#pragma once
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "snvc/ops/common.hpp"

namespace snvc::ops::detail {

using Ext = std::array<int64_t, 3>;

// Elements [first, first + count) of t, bound from the 16-byte boundary at or below `first`; `skew` elements
// (0..3) precede `first` in the binding.
struct Span {
  vk::Region region;
  uint32_t skew = 0;
};
Span span(const vk::Tensor& t, int64_t first, int64_t count);
inline vk::Binding read(const Span& s) { return read_texels(s.region); }
inline vk::Binding write(const Span& s) { return write_texels(s.region); }

// The most elements one R32F span may cover (the device limit less the largest skew).
int64_t span_limit(const vk::Context& ctx);

// Elements covered by a box of extent e in a tensor whose (axis 0, axis 1, axis 2) strides are (s0, s1, 1).
inline int64_t box_span(const Ext& e, int64_t s0, int64_t s1) {
  return (e[0] - 1) * s0 + (e[1] - 1) * s1 + e[2];
}

// The largest v in [1, hi] with ok(v) (ok is monotone: true up to some point); 0 if hi < 1 or ok(1) fails.
int64_t largest(int64_t hi, const std::function<bool(int64_t)>& ok);

struct Box {
  Ext origin{0, 0, 0}, extent{1, 1, 1};
};

// Splits the index space [0, dims) into boxes: slabs (b0, d1, d2) if one (1, d1, d2) slab fits, else rows
// (1, b1, d2), else pieces (1, 1, b2), each the largest for which fits(extent) holds. Throws (naming `what`)
// if not even a single element fits. `max_extent` caps each axis (dispatch group-count limits).
std::vector<Box> split_boxes(const Ext& dims, const Ext& max_extent,
                             const std::function<bool(const Ext&)>& fits, const std::string& what);

constexpr int64_t kMaxGroups = 65535;  // the minimum maxComputeWorkGroupCount every Vulkan device has

}  // namespace snvc::ops::detail
