#include "snvc/ops/common.hpp"

#include <algorithm>

#include "snvc/error.hpp"

namespace snvc::ops {

vk::Binding read_texels(const vk::Region& r, VkFormat f) { return {vk::BindKind::kUniformTexel, r, false, f}; }
vk::Binding read_texels(const vk::Tensor& t, VkFormat f) { return read_texels(t.region(), f); }
vk::Binding write_texels(const vk::Region& r, VkFormat f) { return {vk::BindKind::kStorageTexel, r, true, f}; }
vk::Binding write_texels(const vk::Tensor& t, VkFormat f) { return write_texels(t.region(), f); }

void expect_shape(const vk::Tensor& t, const vk::Shape& s, const std::string& what) {
  if (t.shape() != s)
    throw Error(what + ": tensor '" + t.name() + "' has shape " + vk::shape_str(t.shape()) + ", expected " +
                vk::shape_str(s));
}

int64_t aligned_samples(int64_t fit, int64_t total, std::initializer_list<int64_t> per_sample_elems,
                        const std::string& what) {
  if (fit >= total) return total;
  // Samples per 16-byte-aligned step: 4 / gcd(elements, 4) for each tensor; these are powers of two, so their
  // least common multiple is the largest.
  int64_t m = 1;
  for (int64_t e : per_sample_elems) m = std::max(m, e % 4 == 0 ? int64_t{1} : (e % 2 == 0 ? int64_t{2} : int64_t{4}));
  const int64_t per = fit / m * m;
  if (per < 1)
    throw Error(what + ": a batch split under the device's binding limit would start a binding off a 16-byte "
                "boundary (per-sample sizes not a multiple of 4 elements); use a smaller batch");
  return per;
}

uint32_t shuffle_subgroup_size(const vk::Context& ctx) {
  const auto& d = ctx.info();
  if (d.subgroup_size == 8 || d.subgroup_size == 16 || d.subgroup_size == 32) return d.subgroup_size;
  for (uint32_t s : {32u, 16u, 8u})
    if (d.max_subgroup_size && d.min_subgroup_size <= s && s <= d.max_subgroup_size) return s;
  throw Error("device '" + d.name + "' runs " + std::to_string(d.subgroup_size) +
              "-lane subgroups; snvc's kernels need 8, 16 or 32 (or subgroup size control)");
}

}  // namespace snvc::ops
