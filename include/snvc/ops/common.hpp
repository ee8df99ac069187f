// Shared op vocabulary: activations, residual placement, and helpers to bind tensors to shaders.
#pragma once
#include <cstdint>
#include <initializer_list>
#include <string>

#include "snvc/vk/context.hpp"
#include "snvc/vk/recorder.hpp"
#include "snvc/vk/tensor.hpp"

namespace snvc::ops {

enum class Activation : uint32_t { kNone = 0, kRelu = 1, kSigmoid = 2 };
// Where a residual tensor is added in a fused epilogue: y = act(x + r) or y = act(x) + r.
enum class Residual : uint32_t { kNone = 0, kBeforeAct = 1, kAfterAct = 2 };

// Reads through a uniform texel buffer (R32F by default), the fast load path on lavapipe.
vk::Binding read_texels(const vk::Tensor& t, VkFormat f = VK_FORMAT_R32_SFLOAT);
vk::Binding read_texels(const vk::Region& r, VkFormat f = VK_FORMAT_R32_SFLOAT);
// Writes through a storage texel buffer (R32F by default).
vk::Binding write_texels(const vk::Tensor& t, VkFormat f = VK_FORMAT_R32_SFLOAT);
vk::Binding write_texels(const vk::Region& r, VkFormat f = VK_FORMAT_R32_SFLOAT);

// Samples per dispatch when a batch must be split so that every binding stays under the device's limits:
// at most `fit` samples, rounded down so that each chunk starts on an `align_bytes` boundary (a power of two:
// 16 for texel views here, minStorageBufferOffsetAlignment for storage buffers) of every tensor whose per-sample
// element count is listed. Throws naming `what` when no such chunk exists.
int64_t aligned_samples(int64_t fit, int64_t total, std::initializer_list<int64_t> per_sample_elems, const std::string& what,
                        uint64_t align_bytes = 16);

// Number of workgroups of `size` needed to cover n items.
inline uint32_t groups(uint64_t n, uint32_t size) { return static_cast<uint32_t>((n + size - 1) / size); }

// Throws unless the tensor has exactly this shape; `what` names the op and the operand.
void expect_shape(const vk::Tensor& t, const vk::Shape& s, const std::string& what);

// Which conv_igemm kernel family a conv of `cout` output channels runs (SNVC_CONV_EXCHANGE = auto | subgroup |
// shared, passed as `env`; null or empty = auto):
//   subgroup: lanes exchange input texels by subgroup shuffle, `width` = the device's subgroup size (4, 8, 16 or
//     32, or one of them through subgroup size control) — lavapipe, NVIDIA, AMD RDNA, Intel with size control;
//   shared: through workgroup shared memory (conv_igemm_wg*), `width` 8 / 16 / 32 for up to 32 / 64 / more output
//     channels (fewer padded channels than a wide subgroup) — any subgroup size, no shuffles needed (64-lane GPUs
//     without size control). auto takes subgroup where the device allows it, else shared.
// With the shared family, a conv of at most 4 output channels runs conv_igemm_x1 instead (no exchange, `width` 1:
// one invocation per tile computes its 4 channels; a 1-channel head pads to 4 channels, not 16). Not with the
// subgroup family: on lavapipe x1 took 2x the time of the 8-lane split kernel on V-A's 1-channel head (each
// lane fetches its own input texels: 1 fetch per 4 vec4 products instead of 1 per 16). There, at width 8 or more
// and where the device has subgroup arithmetic, such a conv runs conv_igemm_sg*_sumk (`sum_k`): the lanes of a
// subgroup take interleaved K blocks of the same tile, each with its own fetches and no exchange, and subgroupAdd
// sums them (V-A's 1-channel head on lavapipe: 131-140 -> 83-93 ms at batch 16, against the split kernel that pads
// to 16 channels).
struct ConvKernelChoice {
  bool shared = false;  // conv_igemm_wg* (else conv_igemm_sg*, or conv_igemm_x1 at width 1)
  uint32_t width = 8;   // lanes per row of the workgroup
  bool sum_k = false;   // conv_igemm_sg*_sumk (at most 4 output channels: the lanes split K)
};
ConvKernelChoice conv_kernel_choice(const vk::DeviceInfo& d, int cout, const char* env);

}  // namespace snvc::ops
