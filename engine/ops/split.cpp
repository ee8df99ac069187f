#include "split.hpp"

#include <algorithm>

#include "snvc/error.hpp"
#include "snvc/vk/context.hpp"

namespace snvc::ops::detail {

Span span(const vk::Tensor& t, int64_t first, int64_t count) {
  if (first < 0 || count <= 0 || first + count > t.numel())
    throw Error("tensor '" + t.name() + "': span [" + std::to_string(first) + ", +" + std::to_string(count) +
                ") out of range");
  const vk::Region full = t.region();
  const uint64_t byte = static_cast<uint64_t>(first) * 4;
  const uint32_t skew = static_cast<uint32_t>(((full.offset + byte) % 16) / 4);
  // The view may start up to 12 bytes before the tensor (a slice's parent owns them); it is never written
  // there.
  vk::Region r = full;
  r.offset = full.offset + byte - skew * 4;
  r.size = (static_cast<uint64_t>(count + skew) * 4 + 15) / 16 * 16;
  if (full.mapped)
    r.mapped = full.mapped + static_cast<std::ptrdiff_t>(byte) - static_cast<std::ptrdiff_t>(skew * 4);
  return {r, skew};
}

int64_t span_limit(const vk::Context& ctx) { return static_cast<int64_t>(ctx.max_texels(4)) - 3; }

int64_t largest(int64_t hi, const std::function<bool(int64_t)>& ok) {
  if (hi < 1 || !ok(1)) return 0;
  int64_t lo = 1;
  while (lo < hi) {
    const int64_t mid = lo + (hi - lo + 1) / 2;
    if (ok(mid))
      lo = mid;
    else
      hi = mid - 1;
  }
  return lo;
}

std::vector<Box> split_boxes(const Ext& dims, const Ext& max_extent,
                             const std::function<bool(const Ext&)>& fits, const std::string& what) {
  std::vector<Box> boxes;
  for (int64_t d : dims)
    if (d <= 0) return boxes;
  const bool rows_fit = dims[2] <= max_extent[2] && dims[1] <= max_extent[1];
  if (rows_fit && fits({1, dims[1], dims[2]})) {
    const int64_t b0 = largest(std::min(dims[0], max_extent[0]), [&](int64_t v) {
      return fits({v, dims[1], dims[2]});
    });
    for (int64_t o = 0; o < dims[0]; o += b0)
      boxes.push_back({{o, 0, 0}, {std::min(b0, dims[0] - o), dims[1], dims[2]}});
    return boxes;
  }
  if (dims[2] <= max_extent[2] && fits({1, 1, dims[2]})) {
    const int64_t b1 = largest(std::min(dims[1], max_extent[1]), [&](int64_t v) {
      return fits({1, v, dims[2]});
    });
    for (int64_t o0 = 0; o0 < dims[0]; ++o0)
      for (int64_t o = 0; o < dims[1]; o += b1)
        boxes.push_back({{o0, o, 0}, {1, std::min(b1, dims[1] - o), dims[2]}});
    return boxes;
  }
  const int64_t b2 = largest(std::min(dims[2], max_extent[2]), [&](int64_t v) { return fits({1, 1, v}); });
  if (b2 == 0) throw Error(what + ": not even one element fits the device's binding limit");
  for (int64_t o0 = 0; o0 < dims[0]; ++o0)
    for (int64_t o1 = 0; o1 < dims[1]; ++o1)
      for (int64_t o = 0; o < dims[2]; o += b2)
        boxes.push_back({{o0, o1, o}, {1, 1, std::min(b2, dims[2] - o)}});
  return boxes;
}

}  // namespace snvc::ops::detail
