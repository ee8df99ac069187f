#include "snvc/vk/recorder.hpp"

#include <cstring>

#include "snvc/error.hpp"
#include "snvc/vk/context.hpp"

namespace snvc::vk {

namespace {
constexpr uint32_t kSetsPerPool = 256;
constexpr uint32_t kMaxTimedDispatches = 8192;
}  // namespace

Recorder::Recorder(Context& ctx) : ctx_(ctx) {
  VkCommandPoolCreateInfo pi{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pi.queueFamilyIndex = ctx.queue_family();
  SNVC_VK(vkCreateCommandPool(ctx.device(), &pi, nullptr, &pool_));
  VkCommandBufferAllocateInfo ai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  ai.commandPool = pool_;
  ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  ai.commandBufferCount = 1;
  SNVC_VK(vkAllocateCommandBuffers(ctx.device(), &ai, &cmd_));
  VkFenceCreateInfo fi{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  SNVC_VK(vkCreateFence(ctx.device(), &fi, nullptr, &fence_));
  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  SNVC_VK(vkBeginCommandBuffer(cmd_, &bi));
  if (ctx.options().timestamps && ctx.info().timestamps) {
    VkQueryPoolCreateInfo qi{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
    qi.queryType = VK_QUERY_TYPE_TIMESTAMP;
    qi.queryCount = 2 * kMaxTimedDispatches;
    SNVC_VK(vkCreateQueryPool(ctx.device(), &qi, nullptr, &queries_));
    query_capacity_ = qi.queryCount;
    vkCmdResetQueryPool(cmd_, queries_, 0, query_capacity_);
  }
}

Recorder::~Recorder() {
  VkDevice dev = ctx_.device();
  for (auto v : views_) vkDestroyBufferView(dev, v, nullptr);
  for (auto p : desc_pools_) vkDestroyDescriptorPool(dev, p, nullptr);
  if (queries_) vkDestroyQueryPool(dev, queries_, nullptr);
  vkDestroyFence(dev, fence_, nullptr);
  vkDestroyCommandPool(dev, pool_, nullptr);
}

VkDescriptorSet Recorder::allocate_set(VkDescriptorSetLayout layout) {
  if (desc_pools_.empty() || sets_in_pool_ == kSetsPerPool) {
    const VkDescriptorPoolSize sizes[3] = {{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, kSetsPerPool * 8},
                                           {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, kSetsPerPool * 8},
                                           {VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER, kSetsPerPool * 4}};
    VkDescriptorPoolCreateInfo ci{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
    ci.maxSets = kSetsPerPool;
    ci.poolSizeCount = 3;
    ci.pPoolSizes = sizes;
    VkDescriptorPool p;
    SNVC_VK(vkCreateDescriptorPool(ctx_.device(), &ci, nullptr, &p));
    desc_pools_.push_back(p);
    sets_in_pool_ = 0;
  }
  VkDescriptorSetAllocateInfo ai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
  ai.descriptorPool = desc_pools_.back();
  ai.descriptorSetCount = 1;
  ai.pSetLayouts = &layout;
  VkDescriptorSet set;
  SNVC_VK(vkAllocateDescriptorSets(ctx_.device(), &ai, &set));
  ++sets_in_pool_;
  return set;
}

void Recorder::barrier() {
  VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_SHADER_READ_BIT;
  mb.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
  vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 1, &mb, 0,
                       nullptr, 0, nullptr);
  written_.clear();
  read_.clear();
  ++barriers_;
}

void Recorder::dispatch(const Pipeline& p, const std::vector<Binding>& bindings, const void* push,
                        uint32_t push_bytes, uint32_t gx, uint32_t gy, uint32_t gz, const std::string& label) {
  if (ended_) throw Error("Recorder::dispatch after submit (" + label + ")");
  const auto& d = p.desc();
  if (bindings.size() != d.bindings.size())
    throw Error(label + ": " + std::to_string(bindings.size()) + " bindings given, shader " + d.shader + " has " +
                std::to_string(d.bindings.size()));
  if (push_bytes != d.push_bytes) throw Error(label + ": push constant size mismatch for shader " + d.shader);
  if (gx == 0 || gy == 0 || gz == 0) return;  // empty work: nothing to record
  const uint64_t limit = ctx_.max_bind_range();
  bool hazard = false;
  for (size_t i = 0; i < bindings.size(); ++i) {
    const auto& b = bindings[i];
    if (b.kind != d.bindings[i]) throw Error(label + ": binding " + std::to_string(i) + " has the wrong kind");
    if (b.kind == BindKind::kStorage && b.region.size > limit)
      throw Error(label + ": binding " + std::to_string(i) + " spans " + std::to_string(b.region.size) +
                  " bytes, above the bindable limit of " + std::to_string(limit) + " (split the dispatch)");
    for (const auto& w : written_) hazard |= w.overlaps(b.region);
    if (b.writes)
      for (const auto& r : read_) hazard |= r.overlaps(b.region);
  }
  if (hazard) barrier();
  VkDescriptorSet set = allocate_set(p.set_layout());
  std::vector<VkWriteDescriptorSet> writes(bindings.size());
  std::vector<VkDescriptorBufferInfo> infos(bindings.size());
  std::vector<VkBufferView> views(bindings.size());
  for (size_t i = 0; i < bindings.size(); ++i) {
    const auto& b = bindings[i];
    auto& w = writes[i];
    w = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
    w.dstSet = set;
    w.dstBinding = static_cast<uint32_t>(i);
    w.descriptorCount = 1;
    if (b.kind == BindKind::kStorage) {
      w.descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
      infos[i] = {b.region.buffer, b.region.offset, b.region.size};
      w.pBufferInfo = &infos[i];
    } else {
      const uint64_t texel = (b.format == VK_FORMAT_R32G32B32A32_SFLOAT || b.format == VK_FORMAT_R32G32B32A32_UINT ||
                              b.format == VK_FORMAT_R32G32B32A32_SINT) ? 16 : 4;
      const uint64_t elements = b.region.size / texel;
      if (elements > ctx_.max_texels(texel))
        throw Error(label + ": texel binding " + std::to_string(i) + " has " + std::to_string(elements) +
                    " texels, above the bindable limit of " + std::to_string(ctx_.max_texels(texel)) +
                    " (split the dispatch)");
      VkBufferViewCreateInfo vi{VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO};
      vi.buffer = b.region.buffer;
      vi.format = b.format;
      vi.offset = b.region.offset;
      vi.range = elements * texel;
      SNVC_VK(vkCreateBufferView(ctx_.device(), &vi, nullptr, &views[i]));
      views_.push_back(views[i]);
      w.descriptorType = b.kind == BindKind::kUniformTexel ? VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER
                                                            : VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER;
      w.pTexelBufferView = &views[i];
    }
  }
  vkUpdateDescriptorSets(ctx_.device(), static_cast<uint32_t>(writes.size()), writes.data(), 0, nullptr);
  vkCmdBindPipeline(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, p.handle());
  vkCmdBindDescriptorSets(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, p.layout(), 0, 1, &set, 0, nullptr);
  if (push_bytes) vkCmdPushConstants(cmd_, p.layout(), VK_SHADER_STAGE_COMPUTE_BIT, 0, push_bytes, push);
  const uint32_t q = static_cast<uint32_t>(labels_.size()) * 2;
  const bool timed = queries_ && q + 1 < query_capacity_;
  if (timed) vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, queries_, q);
  vkCmdDispatch(cmd_, gx, gy, gz);
  if (timed) vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, queries_, q + 1);
  labels_.push_back(label);
  for (const auto& b : bindings) (b.writes ? written_ : read_).push_back(b.region);
}

void Recorder::submit_and_wait() {
  if (!ended_) {
    VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
    mb.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
    vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &mb, 0, nullptr,
                         0, nullptr);
    SNVC_VK(vkEndCommandBuffer(cmd_));
    ended_ = true;
  }
  SNVC_VK(vkResetFences(ctx_.device(), 1, &fence_));
  VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cmd_;
  SNVC_VK(vkQueueSubmit(ctx_.queue(), 1, &si, fence_));
  SNVC_VK(vkWaitForFences(ctx_.device(), 1, &fence_, VK_TRUE, UINT64_MAX));
  timings_.clear();
  if (queries_ && !labels_.empty()) {
    const uint32_t n = static_cast<uint32_t>(std::min<size_t>(labels_.size(), query_capacity_ / 2));
    std::vector<uint64_t> ts(2 * n);
    SNVC_VK(vkGetQueryPoolResults(ctx_.device(), queries_, 0, 2 * n, ts.size() * 8, ts.data(), 8,
                                  VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
    // A reset inside the command buffer precedes every replay.
    const double period = ctx_.info().timestamp_period_ns;
    for (uint32_t i = 0; i < n; ++i)
      timings_.push_back({labels_[i], static_cast<double>(ts[2 * i + 1] - ts[2 * i]) * period * 1e-6});
  }
}

const Tensor& Recorder::scratch(const std::string& slot, int64_t floats) {
  auto it = scratch_.find(slot);
  if (it != scratch_.end() && it->second.numel() >= floats) return it->second;
  if (it != scratch_.end()) keep(it->second.allocation());
  Tensor t = Tensor::create(ctx_, {floats}, slot);
  keep(t.allocation());
  return scratch_[slot] = std::move(t);
}

}  // namespace snvc::vk
