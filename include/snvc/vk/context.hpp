// Vulkan instance + one compute device + its queue, memory pools, pipeline cache and validation messages.
// Device choice: SNVC_DEVICE (an index from `snvc devices`, or a substring of the device name), else the first
// discrete GPU, then integrated, virtual, CPU (lavapipe).
#pragma once
#include <vulkan/vulkan.h>

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace snvc::vk {

struct DeviceInfo {
  uint32_t index = 0;
  std::string name;
  std::string type;  // discrete, integrated, virtual, cpu, other
  std::string driver;
  uint32_t api_version = 0;
  uint8_t uuid[VK_UUID_SIZE]{};
  uint64_t max_storage_buffer_range = 0;
  uint64_t max_texel_buffer_elements = 0;
  uint32_t max_shared_memory = 0;
  uint32_t max_workgroup_invocations = 0;
  uint32_t max_push_constants = 0;
  uint32_t subgroup_size = 0;
  uint32_t min_subgroup_size = 0, max_subgroup_size = 0;  // subgroup size control range (0 if unsupported)
  bool subgroup_shuffle = false;
  bool subgroup_arithmetic = false;  // subgroupAdd and kin in compute shaders
  bool timestamps = false;        // compute queue timestamps
  double timestamp_period_ns = 0;
  bool host_visible_device_local = false;  // zero-copy host access (lavapipe, UMA)
  uint64_t device_local_heap = 0;
  VkPhysicalDeviceType vk_type = VK_PHYSICAL_DEVICE_TYPE_OTHER;
};

struct ContextOptions {
  std::string device;                 // overrides SNVC_DEVICE when set
  int validation = -1;                // 1 on, 0 off, -1: SNVC_VALIDATION env (default off)
  bool timestamps = false;            // per-dispatch timestamp queries
  bool force_staging = false;         // use a staging pool even when device memory is host-visible (tests)
  uint64_t max_bind_range = 0;        // lower the bound-range limit below the device's (tests); 0 = device limit
  uint64_t max_storage_range = 0;     // lower only the storage-buffer range (tests: where texel buffers reach
                                      // further, as on lavapipe: 128 M texels against 128 MiB); 0 = as above
  uint64_t pool_block_bytes = 256ull << 20;
  bool persist_pipeline_cache = true;
};

class Pools;
class PipelineCache;

class Context {
 public:
  explicit Context(const ContextOptions& opts = {});
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  static std::vector<DeviceInfo> enumerate();

  const DeviceInfo& info() const { return info_; }
  const ContextOptions& options() const { return opts_; }
  VkDevice device() const { return device_; }
  VkPhysicalDevice physical() const { return physical_; }
  VkQueue queue() const { return queue_; }
  uint32_t queue_family() const { return queue_family_; }
  // The largest byte range one descriptor may bind (device limit, or the lower test override).
  uint64_t max_bind_range() const;
  // The most texels of `texel_bytes` one texel-buffer descriptor may span (device limit and the test override).
  uint64_t max_texels(uint64_t texel_bytes) const;
  Pools& pools() { return *pools_; }
  PipelineCache& pipelines() { return *pipelines_; }

  bool validation_enabled() const { return messenger_ != VK_NULL_HANDLE; }
  // Validation-layer warnings and errors seen so far (and clear them).
  std::vector<std::string> take_validation_messages();
  void add_validation_message(std::string m);

 private:
  void release();  // destroys whatever exists, in reverse order (destructor and failed constructor)
  ContextOptions opts_;
  DeviceInfo info_;
  VkInstance instance_ = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  VkPhysicalDevice physical_ = VK_NULL_HANDLE;
  VkDevice device_ = VK_NULL_HANDLE;
  VkQueue queue_ = VK_NULL_HANDLE;
  uint32_t queue_family_ = 0;
  std::unique_ptr<Pools> pools_;
  std::unique_ptr<PipelineCache> pipelines_;
  std::mutex msg_mutex_;
  std::vector<std::string> messages_;
};

// Throws snvc::Error("<call> failed: VK_ERROR_...") for any result other than VK_SUCCESS.
void check(VkResult r, const char* call);
const char* result_name(VkResult r);

}  // namespace snvc::vk

#define SNVC_VK(call) ::snvc::vk::check((call), #call)
