#include "snvc/ops/common.hpp"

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

uint32_t shuffle_subgroup_size(const vk::Context& ctx) {
  const auto& d = ctx.info();
  if (d.subgroup_size == 8 || d.subgroup_size == 16 || d.subgroup_size == 32) return d.subgroup_size;
  for (uint32_t s : {32u, 16u, 8u})
    if (d.max_subgroup_size && d.min_subgroup_size <= s && s <= d.max_subgroup_size) return s;
  throw Error("device '" + d.name + "' runs " + std::to_string(d.subgroup_size) +
              "-lane subgroups; snvc's kernels need 8, 16 or 32 (or subgroup size control)");
}

}  // namespace snvc::ops
