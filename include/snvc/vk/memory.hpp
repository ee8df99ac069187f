// Device memory: tensors are sub-allocated from a few large blocks, one VkBuffer per block.
// Pools: weights (long-lived), activations, staging (host-visible, only when device memory is not).
#pragma once
#include <vulkan/vulkan.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace snvc::vk {

class Context;

enum class PoolKind { kWeights = 0, kActivations = 1, kStaging = 2 };

// A byte range of one block's VkBuffer. `mapped` points at its first byte when the memory is host-visible.
struct Region {
  VkBuffer buffer = VK_NULL_HANDLE;
  VkDeviceSize offset = 0;
  VkDeviceSize size = 0;
  uint8_t* mapped = nullptr;
  bool overlaps(const Region& o) const {
    return buffer == o.buffer && offset < o.offset + o.size && o.offset < offset + size;
  }
  Region sub(VkDeviceSize off, VkDeviceSize bytes) const {
    return Region{buffer, offset + off, bytes, mapped ? mapped + off : nullptr};
  }
};

// An owned allocation: returns its range to the pool when destroyed.
class Allocation {
 public:
  Allocation(class Pools* pools, PoolKind kind, uint32_t block, Region r) : pools_(pools), kind_(kind), block_(block), region_(r) {}
  ~Allocation();
  Allocation(const Allocation&) = delete;
  Allocation& operator=(const Allocation&) = delete;
  const Region& region() const { return region_; }

 private:
  class Pools* pools_;
  PoolKind kind_;
  uint32_t block_;
  Region region_;
};

struct PoolStats {
  uint64_t blocks = 0, reserved_bytes = 0, used_bytes = 0, peak_used_bytes = 0;
};

class Pools {
 public:
  explicit Pools(Context& ctx);
  ~Pools();
  Pools(const Pools&) = delete;
  Pools& operator=(const Pools&) = delete;

  // Bytes are rounded up to the alignment every descriptor kind needs (storage, texel, 16-byte vec4).
  std::shared_ptr<Allocation> allocate(PoolKind kind, uint64_t bytes, const std::string& what);
  void release(PoolKind kind, uint32_t block, const Region& r);
  PoolStats stats(PoolKind kind) const;
  bool device_is_host_visible() const { return host_visible_; }
  uint64_t alignment() const { return alignment_; }

 private:
  struct Block {
    VkDeviceMemory memory = VK_NULL_HANDLE;
    VkBuffer buffer = VK_NULL_HANDLE;
    uint64_t size = 0;
    uint8_t* mapped = nullptr;
    std::vector<std::pair<uint64_t, uint64_t>> free;  // (offset, size), sorted by offset
  };
  struct Pool {
    std::vector<Block> blocks;
    PoolStats stats;
  };
  uint32_t new_block(PoolKind kind, uint64_t bytes, const std::string& what);

  Context& ctx_;
  bool host_visible_ = false;
  uint32_t device_type_index_ = 0, staging_type_index_ = 0;
  uint64_t alignment_ = 256;
  Pool pools_[3];
};

}  // namespace snvc::vk
