#include "snvc/ops/common.hpp"

#include <algorithm>
#include <string>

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
                        const std::string& what, uint64_t align_bytes) {
  if (fit >= total) return total;
  // Samples per aligned step: align / gcd(bytes per sample, align) for each tensor; these are powers of two, so
  // their least common multiple is the largest.
  int64_t m = 1;
  for (int64_t e : per_sample_elems) {
    const uint64_t bytes = static_cast<uint64_t>(e) * 4;
    uint64_t g = align_bytes;
    while (g > 1 && bytes % g != 0) g /= 2;
    m = std::max<int64_t>(m, static_cast<int64_t>(align_bytes / g));
  }
  const int64_t per = fit / m * m;
  if (per < 1)
    throw Error(what + ": a batch split under the device's binding limit would start a binding off a " +
                std::to_string(align_bytes) + "-byte boundary (per-sample sizes not a multiple of it); use a smaller "
                "batch");
  return per;
}

namespace {

// 0 where the device runs no subgroup-shuffle kernel.
uint32_t shuffle_width(const vk::DeviceInfo& d) {
  if (!d.subgroup_shuffle) return 0;
  if (d.subgroup_size == 4 || d.subgroup_size == 8 || d.subgroup_size == 16 || d.subgroup_size == 32)
    return d.subgroup_size;
  for (uint32_t s : {32u, 16u, 8u, 4u})
    if (d.max_subgroup_size && d.min_subgroup_size <= s && s <= d.max_subgroup_size) return s;
  return 0;
}

}  // namespace

ConvKernelChoice conv_kernel_choice(const vk::DeviceInfo& d, int cout, const char* env) {
  const std::string e = env ? env : "";
  if (!e.empty() && e != "auto" && e != "subgroup" && e != "shared")
    throw Error("SNVC_CONV_EXCHANGE='" + e + "': expected auto, subgroup or shared");
  const uint32_t sw = shuffle_width(d);
  if (e == "subgroup" && !sw)
    throw Error("SNVC_CONV_EXCHANGE=subgroup: device '" + d.name + "' runs " + std::to_string(d.subgroup_size) +
                "-lane subgroups" + (d.subgroup_shuffle ? "" : " without shuffles") +
                "; the subgroup kernels need 4, 8, 16 or 32 lanes with shuffles (or subgroup size control)");
  if (e != "shared" && sw) return {false, sw, sw >= 8 && cout <= 4 && d.subgroup_arithmetic};
  const uint32_t c4 = (static_cast<uint32_t>(std::max(cout, 1)) + 3) / 4;
  if (c4 == 1) return {false, 1};
  return {true, c4 <= 8 ? 8u : c4 <= 16 ? 16u : 32u};
}

}  // namespace snvc::ops
