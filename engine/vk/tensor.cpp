#include "snvc/vk/tensor.hpp"

#include <cstring>

#include "snvc/error.hpp"
#include "snvc/vk/context.hpp"

namespace snvc::vk {

std::string shape_str(const Shape& s) {
  std::string out = "[";
  for (size_t i = 0; i < s.size(); ++i) out += (i ? ", " : "") + std::to_string(s[i]);
  return out + "]";
}

int64_t numel(const Shape& s) {
  int64_t n = 1;
  for (auto d : s) n *= d;
  return n;
}

Tensor Tensor::create(Context& ctx, const Shape& shape, const std::string& name, PoolKind pool) {
  for (auto d : shape)
    if (d <= 0) throw Error("tensor " + name + ": invalid shape " + shape_str(shape));
  Tensor t;
  t.shape_ = shape;
  t.name_ = name;
  t.alloc_ = ctx.pools().allocate(pool, (static_cast<uint64_t>(vk::numel(shape)) * 4 + 15) / 16 * 16,
                                  name.empty() ? "tensor " + shape_str(shape) : name);
  return t;
}

Tensor Tensor::in_allocation(std::shared_ptr<Allocation> a, uint64_t offset, const Shape& shape,
                             const std::string& name) {
  Tensor t;
  t.shape_ = shape;
  t.name_ = name;
  if (!a || offset + (t.bytes() + 15) / 16 * 16 > a->region().size)
    throw Error("tensor " + name + ": placement outside its allocation");
  t.alloc_ = std::move(a);
  t.offset_ = offset;
  return t;
}

Region Tensor::region() const { return alloc_->region().sub(offset_, (bytes() + 15) / 16 * 16); }

Region Tensor::region(int64_t first, int64_t count) const {
  if (first < 0 || count < 0 || first + count > numel()) throw Error("tensor " + name_ + ": region out of range");
  return alloc_->region().sub(offset_ + static_cast<uint64_t>(first) * 4, (static_cast<uint64_t>(count) * 4 + 15) / 16 * 16);
}

Tensor Tensor::view(const Shape& shape) const {
  if (vk::numel(shape) != numel())
    throw Error("tensor " + name_ + ": cannot view " + shape_str(shape_) + " as " + shape_str(shape));
  Tensor t = *this;
  t.shape_ = shape;
  return t;
}

Tensor Tensor::slice0(int64_t first, int64_t count) const {
  if (shape_.empty() || first < 0 || count <= 0 || first + count > shape_[0])
    throw Error("tensor " + name_ + ": slice out of range");
  Tensor t = *this;
  t.shape_[0] = count;
  const int64_t inner = numel() / shape_[0];
  t.offset_ = offset_ + static_cast<uint64_t>(first * inner) * 4;
  return t;
}

namespace {

// Copies between host memory and a region: direct when mapped, else through a staging block.
void transfer(Context& ctx, const Region& dst_or_src, void* host, uint64_t bytes, bool to_device) {
  if (dst_or_src.mapped) {
    if (to_device) std::memcpy(dst_or_src.mapped, host, bytes);
    else std::memcpy(host, dst_or_src.mapped, bytes);
    return;
  }
  auto staging = ctx.pools().allocate(PoolKind::kStaging, bytes, "staging");
  const Region& s = staging->region();
  if (to_device) std::memcpy(s.mapped, host, bytes);
  VkCommandPool pool;
  VkCommandPoolCreateInfo pi{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pi.queueFamilyIndex = ctx.queue_family();
  pi.flags = VK_COMMAND_POOL_CREATE_TRANSIENT_BIT;
  SNVC_VK(vkCreateCommandPool(ctx.device(), &pi, nullptr, &pool));
  VkFence fence = VK_NULL_HANDLE;
  try {
    VkCommandBufferAllocateInfo ai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    ai.commandPool = pool;
    ai.commandBufferCount = 1;
    VkCommandBuffer cb;
    SNVC_VK(vkAllocateCommandBuffers(ctx.device(), &ai, &cb));
    VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    SNVC_VK(vkBeginCommandBuffer(cb, &bi));
    VkBufferCopy c{to_device ? s.offset : dst_or_src.offset, to_device ? dst_or_src.offset : s.offset, bytes};
    vkCmdCopyBuffer(cb, to_device ? s.buffer : dst_or_src.buffer, to_device ? dst_or_src.buffer : s.buffer, 1, &c);
    VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    mb.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
    mb.dstAccessMask = to_device ? VK_ACCESS_SHADER_READ_BIT : VK_ACCESS_HOST_READ_BIT;
    vkCmdPipelineBarrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT,
                         to_device ? VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT : VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &mb, 0,
                         nullptr, 0, nullptr);
    SNVC_VK(vkEndCommandBuffer(cb));
    VkFenceCreateInfo fi{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    SNVC_VK(vkCreateFence(ctx.device(), &fi, nullptr, &fence));
    VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
    si.commandBufferCount = 1;
    si.pCommandBuffers = &cb;
    SNVC_VK(vkQueueSubmit(ctx.queue(), 1, &si, fence));
    SNVC_VK(vkWaitForFences(ctx.device(), 1, &fence, VK_TRUE, UINT64_MAX));
  } catch (...) {
    if (fence) vkDestroyFence(ctx.device(), fence, nullptr);
    vkDestroyCommandPool(ctx.device(), pool, nullptr);
    throw;
  }
  vkDestroyFence(ctx.device(), fence, nullptr);
  vkDestroyCommandPool(ctx.device(), pool, nullptr);
  if (!to_device) std::memcpy(host, s.mapped, bytes);
}

}  // namespace

void Tensor::upload(Context& ctx, std::span<const float> data) const {
  if (static_cast<int64_t>(data.size()) != numel())
    throw Error("tensor " + name_ + " " + shape_str(shape_) + ": upload of " + std::to_string(data.size()) +
                " values, expected " + std::to_string(numel()));
  transfer(ctx, region(), const_cast<float*>(data.data()), bytes(), true);
}

void Tensor::upload_words(Context& ctx, std::span<const uint32_t> data) const {
  if (static_cast<int64_t>(data.size()) != numel()) throw Error("tensor " + name_ + ": word upload size mismatch");
  transfer(ctx, region(), const_cast<uint32_t*>(data.data()), bytes(), true);
}

std::vector<float> Tensor::download(Context& ctx) const {
  std::vector<float> out(static_cast<size_t>(numel()));
  transfer(ctx, region(), out.data(), bytes(), false);
  return out;
}

void Tensor::fill(Context& ctx, float v) const {
  std::vector<float> data(static_cast<size_t>(numel()), v);
  upload(ctx, data);
}

}  // namespace snvc::vk
