// Compute pipelines, created once per (shader, specialization constants, subgroup size) and cached; the
// driver's VkPipelineCache is persisted to $XDG_CACHE_HOME/snvc (default ~/.cache/snvc) keyed by device UUID.
#pragma once
#include <vulkan/vulkan.h>

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

namespace snvc::vk {

class Context;

enum class BindKind { kStorage, kUniformTexel, kStorageTexel };

struct PipelineDesc {
  std::string shader;               // stem of shaders/<stem>.comp
  std::vector<BindKind> bindings;   // binding i of set 0
  uint32_t push_bytes = 0;
  std::vector<uint32_t> spec;       // constant_id i = spec[i] (uint32 bit patterns)
  uint32_t required_subgroup = 0;   // 0: any
  auto key() const { return std::tie(shader, bindings, push_bytes, spec, required_subgroup); }
  bool operator<(const PipelineDesc& o) const { return key() < o.key(); }
};

class Pipeline {
 public:
  Pipeline(Context& ctx, const PipelineDesc& d, VkPipelineCache cache);
  ~Pipeline();
  Pipeline(const Pipeline&) = delete;
  Pipeline& operator=(const Pipeline&) = delete;
  const PipelineDesc& desc() const { return desc_; }
  VkPipeline handle() const { return pipeline_; }
  VkPipelineLayout layout() const { return layout_; }
  VkDescriptorSetLayout set_layout() const { return set_layout_; }
  double create_ms() const { return create_ms_; }

 private:
  Context& ctx_;
  PipelineDesc desc_;
  VkShaderModule module_ = VK_NULL_HANDLE;
  VkDescriptorSetLayout set_layout_ = VK_NULL_HANDLE;
  VkPipelineLayout layout_ = VK_NULL_HANDLE;
  VkPipeline pipeline_ = VK_NULL_HANDLE;
  double create_ms_ = 0;
};

class PipelineCache {
 public:
  explicit PipelineCache(Context& ctx);
  ~PipelineCache();  // saves the cache data
  PipelineCache(const PipelineCache&) = delete;
  PipelineCache& operator=(const PipelineCache&) = delete;

  const Pipeline& get(const PipelineDesc& d);
  size_t size() const { return pipelines_.size(); }
  double total_create_ms() const;
  std::string cache_file() const { return file_; }
  size_t loaded_bytes() const { return loaded_bytes_; }
  void save();

 private:
  Context& ctx_;
  VkPipelineCache cache_ = VK_NULL_HANDLE;
  std::string file_;
  size_t loaded_bytes_ = 0;
  std::map<PipelineDesc, std::unique_ptr<Pipeline>> pipelines_;
};

// Every shader compiled into the library, by stem.
bool has_shader(const std::string& stem);

}  // namespace snvc::vk
