// Records many dispatches into one command buffer. Barriers are inserted only where a dispatch reads or writes
// memory that an earlier dispatch since the last barrier wrote, or writes memory that one read (hazard tracking
// by buffer range). The recorded buffer can be submitted repeatedly (record once, replay).
#pragma once
#include <vulkan/vulkan.h>

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "snvc/vk/memory.hpp"
#include "snvc/vk/pipeline.hpp"
#include "snvc/vk/tensor.hpp"

namespace snvc::vk {

struct Binding {
  BindKind kind = BindKind::kStorage;
  Region region;
  bool writes = false;
  VkFormat format = VK_FORMAT_R32G32B32A32_SFLOAT;  // texel buffers only
};

struct DispatchTiming {
  std::string label;
  double ms = 0;
};

class Recorder {
 public:
  explicit Recorder(Context& ctx);
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  void dispatch(const Pipeline& p, const std::vector<Binding>& bindings, const void* push, uint32_t push_bytes,
                uint32_t gx, uint32_t gy, uint32_t gz, const std::string& label);
  // Ends recording on the first call; submits and waits; timings() then holds this run's per-dispatch times.
  void submit_and_wait();
  const std::vector<DispatchTiming>& timings() const { return timings_; }
  size_t dispatches() const { return labels_.size(); }
  size_t barriers() const { return barriers_; }
  // Keeps scratch memory (packed inputs, temporaries) alive as long as the recorded commands.
  void keep(std::shared_ptr<const void> p) { keep_.push_back(std::move(p)); }
  // A scratch tensor of at least `floats` elements, shared by every op recorded here that asks for the same slot
  // (dispatches run in recording order, so sharing costs only hazard barriers); it lives as long as the
  // recording. A larger request replaces it for later ops (the smaller one stays alive for the earlier ones).
  const Tensor& scratch(const std::string& slot, int64_t floats);

 private:
  void barrier();
  VkDescriptorSet allocate_set(VkDescriptorSetLayout layout);

  Context& ctx_;
  VkCommandPool pool_ = VK_NULL_HANDLE;
  VkCommandBuffer cmd_ = VK_NULL_HANDLE;
  VkFence fence_ = VK_NULL_HANDLE;
  VkQueryPool queries_ = VK_NULL_HANDLE;
  uint32_t query_capacity_ = 0;
  std::vector<VkDescriptorPool> desc_pools_;
  uint32_t sets_in_pool_ = 0;
  std::vector<VkBufferView> views_;
  std::vector<Region> written_, read_;
  std::vector<std::string> labels_;
  std::vector<DispatchTiming> timings_;
  std::vector<std::shared_ptr<const void>> keep_;
  std::map<std::string, Tensor> scratch_;
  size_t barriers_ = 0;
  bool ended_ = false;
};

}  // namespace snvc::vk
