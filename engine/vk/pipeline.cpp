#include "snvc/vk/pipeline.hpp"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <span>

#include "snvc/error.hpp"
#include "snvc/vk/context.hpp"

namespace snvc::vk {

const std::map<std::string, std::span<const uint32_t>>& embedded_shaders();  // generated (shader_blobs.cpp)

bool has_shader(const std::string& stem) { return embedded_shaders().count(stem) > 0; }

namespace {

VkDescriptorType descriptor_type(BindKind k) {
  switch (k) {
    case BindKind::kStorage: return VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    case BindKind::kUniformTexel: return VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER;
    case BindKind::kStorageTexel: return VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER;
  }
  return VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
}

std::string cache_dir() {
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) return std::string(x) + "/snvc";
  if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.cache/snvc";
  return "";
}

}  // namespace

Pipeline::Pipeline(Context& ctx, const PipelineDesc& d, VkPipelineCache cache) : ctx_(ctx), desc_(d) {
  const auto& table = embedded_shaders();
  auto it = table.find(d.shader);
  if (it == table.end()) throw Error("no shader named '" + d.shader + "' is compiled into this build");
  const auto t0 = std::chrono::steady_clock::now();
  VkDevice dev = ctx.device();
  try {
    VkShaderModuleCreateInfo mi{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
    mi.codeSize = it->second.size() * sizeof(uint32_t);
    mi.pCode = it->second.data();
    SNVC_VK(vkCreateShaderModule(dev, &mi, nullptr, &module_));
    std::vector<VkDescriptorSetLayoutBinding> binds;
    for (uint32_t i = 0; i < d.bindings.size(); ++i)
      binds.push_back({i, descriptor_type(d.bindings[i]), 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr});
    VkDescriptorSetLayoutCreateInfo li{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
    li.bindingCount = static_cast<uint32_t>(binds.size());
    li.pBindings = binds.data();
    SNVC_VK(vkCreateDescriptorSetLayout(dev, &li, nullptr, &set_layout_));
    VkPushConstantRange pr{VK_SHADER_STAGE_COMPUTE_BIT, 0, d.push_bytes};
    VkPipelineLayoutCreateInfo pli{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
    pli.setLayoutCount = 1;
    pli.pSetLayouts = &set_layout_;
    pli.pushConstantRangeCount = d.push_bytes ? 1 : 0;
    pli.pPushConstantRanges = &pr;
    SNVC_VK(vkCreatePipelineLayout(dev, &pli, nullptr, &layout_));
    std::vector<VkSpecializationMapEntry> entries;
    for (uint32_t i = 0; i < d.spec.size(); ++i) entries.push_back({i, i * 4u, 4});
    VkSpecializationInfo si{static_cast<uint32_t>(entries.size()), entries.data(), d.spec.size() * 4, d.spec.data()};
    VkPipelineShaderStageRequiredSubgroupSizeCreateInfoEXT rs{
        VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_REQUIRED_SUBGROUP_SIZE_CREATE_INFO_EXT};
    VkComputePipelineCreateInfo ci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
    ci.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
    ci.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
    ci.stage.module = module_;
    ci.stage.pName = "main";
    ci.stage.pSpecializationInfo = d.spec.empty() ? nullptr : &si;
    ci.layout = layout_;
    if (d.required_subgroup) {
      const auto& info = ctx.info();
      if (info.max_subgroup_size > 0 && d.required_subgroup != info.subgroup_size) {
        rs.requiredSubgroupSize = d.required_subgroup;
        ci.stage.pNext = &rs;
      } else if (d.required_subgroup != info.subgroup_size) {
        throw Error("shader " + d.shader + " needs subgroup size " + std::to_string(d.required_subgroup) +
                    " but the device runs " + std::to_string(info.subgroup_size));
      }
    }
    SNVC_VK(vkCreateComputePipelines(dev, cache, 1, &ci, nullptr, &pipeline_));
  } catch (...) {
    if (layout_) vkDestroyPipelineLayout(dev, layout_, nullptr);
    if (set_layout_) vkDestroyDescriptorSetLayout(dev, set_layout_, nullptr);
    if (module_) vkDestroyShaderModule(dev, module_, nullptr);
    throw;
  }
  create_ms_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

Pipeline::~Pipeline() {
  VkDevice dev = ctx_.device();
  vkDestroyPipeline(dev, pipeline_, nullptr);
  vkDestroyPipelineLayout(dev, layout_, nullptr);
  vkDestroyDescriptorSetLayout(dev, set_layout_, nullptr);
  vkDestroyShaderModule(dev, module_, nullptr);
}

PipelineCache::PipelineCache(Context& ctx) : ctx_(ctx) {
  std::vector<char> data;
  if (ctx.options().persist_pipeline_cache) {
    const std::string dir = cache_dir();
    if (!dir.empty()) {
      char uuid[2 * VK_UUID_SIZE + 1];
      for (unsigned i = 0; i < VK_UUID_SIZE; ++i) std::snprintf(uuid + 2 * i, 3, "%02x", ctx.info().uuid[i]);
      file_ = dir + "/pipelines-" + uuid + ".bin";
      std::ifstream in(file_, std::ios::binary);
      if (in) data.assign(std::istreambuf_iterator<char>(in), {});
    }
  }
  VkPipelineCacheCreateInfo ci{VK_STRUCTURE_TYPE_PIPELINE_CACHE_CREATE_INFO};
  ci.initialDataSize = data.size();
  ci.pInitialData = data.empty() ? nullptr : data.data();
  // A stale or foreign cache blob is rejected by the driver; start empty then.
  if (vkCreatePipelineCache(ctx.device(), &ci, nullptr, &cache_) != VK_SUCCESS) {
    ci.initialDataSize = 0;
    ci.pInitialData = nullptr;
    data.clear();
    SNVC_VK(vkCreatePipelineCache(ctx.device(), &ci, nullptr, &cache_));
  }
  loaded_bytes_ = data.size();
}

PipelineCache::~PipelineCache() {
  try {
    save();
  } catch (...) {
    // The cache is an optimisation: failing to persist it must not turn a good run into a failure.
  }
  pipelines_.clear();
  vkDestroyPipelineCache(ctx_.device(), cache_, nullptr);
}

void PipelineCache::save() {
  if (file_.empty() || pipelines_.empty()) return;
  size_t n = 0;
  SNVC_VK(vkGetPipelineCacheData(ctx_.device(), cache_, &n, nullptr));
  std::vector<char> data(n);
  SNVC_VK(vkGetPipelineCacheData(ctx_.device(), cache_, &n, data.data()));
  std::error_code ec;
  std::filesystem::create_directories(std::filesystem::path(file_).parent_path(), ec);
  const std::string tmp = file_ + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return;
    out.write(data.data(), static_cast<std::streamsize>(n));
  }
  std::filesystem::rename(tmp, file_, ec);
}

const Pipeline& PipelineCache::get(const PipelineDesc& d) {
  auto it = pipelines_.find(d);
  if (it != pipelines_.end()) return *it->second;
  auto p = std::make_unique<Pipeline>(ctx_, d, cache_);
  return *pipelines_.emplace(d, std::move(p)).first->second;
}

double PipelineCache::total_create_ms() const {
  double t = 0;
  for (const auto& [k, p] : pipelines_) t += p->create_ms();
  return t;
}

}  // namespace snvc::vk
