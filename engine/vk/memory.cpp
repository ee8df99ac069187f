#include "snvc/vk/memory.hpp"

#include <algorithm>
#include <cstring>

#include "snvc/error.hpp"
#include "snvc/vk/context.hpp"

namespace snvc::vk {

namespace {

const char* pool_name(PoolKind k) {
  switch (k) {
    case PoolKind::kWeights: return "weights";
    case PoolKind::kActivations: return "activations";
    case PoolKind::kStaging: return "staging";
  }
  return "?";
}

uint64_t round_up(uint64_t v, uint64_t a) { return (v + a - 1) / a * a; }

}  // namespace

Allocation::~Allocation() { pools_->release(kind_, block_, region_); }

Pools::Pools(Context& ctx) : ctx_(ctx) {
  VkPhysicalDeviceMemoryProperties mp;
  vkGetPhysicalDeviceMemoryProperties(ctx.physical(), &mp);
  const VkMemoryPropertyFlags dl = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
  const VkMemoryPropertyFlags hv = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
  int both = -1, device_only = -1, host = -1;
  for (uint32_t i = 0; i < mp.memoryTypeCount; ++i) {
    const auto f = mp.memoryTypes[i].propertyFlags;
    if ((f & (dl | hv)) == (dl | hv) && both < 0) both = static_cast<int>(i);
    if ((f & dl) && device_only < 0) device_only = static_cast<int>(i);
    if ((f & hv) == hv && host < 0) host = static_cast<int>(i);
  }
  if (device_only < 0 && both < 0) throw Error("device has no device-local memory type");
  if (host < 0) throw Error("device has no host-visible coherent memory type");
  host_visible_ = both >= 0 && !ctx.options().force_staging;
  device_type_index_ = static_cast<uint32_t>(host_visible_ ? both : (device_only >= 0 ? device_only : both));
  staging_type_index_ = static_cast<uint32_t>(host);
  VkPhysicalDeviceProperties props;
  vkGetPhysicalDeviceProperties(ctx.physical(), &props);
  alignment_ = std::max<uint64_t>({256, props.limits.minStorageBufferOffsetAlignment,
                                   props.limits.minTexelBufferOffsetAlignment, 16});
}

Pools::~Pools() {
  for (auto& p : pools_)
    for (auto& b : p.blocks) {
      if (b.buffer) vkDestroyBuffer(ctx_.device(), b.buffer, nullptr);
      if (b.memory) vkFreeMemory(ctx_.device(), b.memory, nullptr);
    }
}

uint32_t Pools::new_block(PoolKind kind, uint64_t bytes, const std::string& what) {
  const bool staging = kind == PoolKind::kStaging;
  Block b;
  b.size = std::max(bytes, round_up(ctx_.options().pool_block_bytes, alignment_));
  VkBufferCreateInfo bi{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  bi.size = b.size;
  bi.usage = VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT;
  if (!staging)
    bi.usage |= VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT |
                VK_BUFFER_USAGE_STORAGE_TEXEL_BUFFER_BIT;
  bi.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  if (VkResult r = vkCreateBuffer(ctx_.device(), &bi, nullptr, &b.buffer); r != VK_SUCCESS)
    throw Error(std::string(r == VK_ERROR_OUT_OF_DEVICE_MEMORY || r == VK_ERROR_OUT_OF_HOST_MEMORY
                                ? "out of device memory"
                                : "vkCreateBuffer failed (" + std::string(result_name(r)) + ")") +
                " creating a " + std::to_string(b.size >> 20) + " MiB block of the " + pool_name(kind) +
                " pool for " + what);
  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(ctx_.device(), b.buffer, &req);
  const uint32_t type = staging ? staging_type_index_ : device_type_index_;
  if (!(req.memoryTypeBits & (1u << type))) {
    vkDestroyBuffer(ctx_.device(), b.buffer, nullptr);
    throw Error("no compatible memory type for the " + std::string(pool_name(kind)) + " pool");
  }
  VkMemoryAllocateInfo ai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
  ai.allocationSize = req.size;
  ai.memoryTypeIndex = type;
  VkResult r = vkAllocateMemory(ctx_.device(), &ai, nullptr, &b.memory);
  if (r != VK_SUCCESS) {
    vkDestroyBuffer(ctx_.device(), b.buffer, nullptr);
    const auto& st = pools_[static_cast<int>(kind)].stats;
    throw Error(std::string(r == VK_ERROR_OUT_OF_DEVICE_MEMORY || r == VK_ERROR_OUT_OF_HOST_MEMORY
                                ? "out of device memory"
                                : "vkAllocateMemory failed (" + std::string(result_name(r)) + ")") +
                " allocating a " + std::to_string(b.size >> 20) + " MiB block of the " + pool_name(kind) +
                " pool for " + what + " (pool already holds " + std::to_string(st.reserved_bytes >> 20) + " MiB)");
  }
  SNVC_VK(vkBindBufferMemory(ctx_.device(), b.buffer, b.memory, 0));
  if (staging || host_visible_) {
    void* p = nullptr;
    SNVC_VK(vkMapMemory(ctx_.device(), b.memory, 0, VK_WHOLE_SIZE, 0, &p));
    b.mapped = static_cast<uint8_t*>(p);
  }
  b.free.push_back({0, b.size});
  auto& pool = pools_[static_cast<int>(kind)];
  pool.stats.blocks++;
  pool.stats.reserved_bytes += b.size;
  pool.blocks.push_back(std::move(b));
  return static_cast<uint32_t>(pool.blocks.size() - 1);
}

std::shared_ptr<Allocation> Pools::allocate(PoolKind kind, uint64_t bytes, const std::string& what) {
  bytes = round_up(std::max<uint64_t>(bytes, 16), alignment_);
  auto& pool = pools_[static_cast<int>(kind)];
  auto take = [&](uint32_t bi) -> std::shared_ptr<Allocation> {
    auto& b = pool.blocks[bi];
    for (size_t i = 0; i < b.free.size(); ++i) {
      auto [off, sz] = b.free[i];
      if (sz < bytes) continue;
      if (sz == bytes) b.free.erase(b.free.begin() + static_cast<long>(i));
      else b.free[i] = {off + bytes, sz - bytes};
      pool.stats.used_bytes += bytes;
      pool.stats.peak_used_bytes = std::max(pool.stats.peak_used_bytes, pool.stats.used_bytes);
      Region r{b.buffer, off, bytes, b.mapped ? b.mapped + off : nullptr};
      return std::make_shared<Allocation>(this, kind, bi, r);
    }
    return nullptr;
  };
  for (uint32_t bi = 0; bi < pool.blocks.size(); ++bi)
    if (auto a = take(bi)) return a;
  return take(new_block(kind, bytes, what));
}

void Pools::release(PoolKind kind, uint32_t block, const Region& r) {
  auto& pool = pools_[static_cast<int>(kind)];
  auto& fl = pool.blocks[block].free;
  const uint64_t off = r.offset, sz = r.size;
  auto it = std::lower_bound(fl.begin(), fl.end(), std::make_pair(off, uint64_t{0}));
  it = fl.insert(it, {off, sz});
  // Coalesce with the next and the previous free range.
  if (it + 1 != fl.end() && it->first + it->second == (it + 1)->first) {
    it->second += (it + 1)->second;
    fl.erase(it + 1);
  }
  if (it != fl.begin() && (it - 1)->first + (it - 1)->second == it->first) {
    (it - 1)->second += it->second;
    fl.erase(it);
  }
  pool.stats.used_bytes -= sz;
}

PoolStats Pools::stats(PoolKind kind) const { return pools_[static_cast<int>(kind)].stats; }

}  // namespace snvc::vk
