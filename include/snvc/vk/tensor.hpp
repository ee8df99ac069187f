// A device tensor: fp32, contiguous, row-major over its shape (NCHW / NCDHW), sub-allocated from a pool.
// Views share the memory (a reshape, or a contiguous slice of leading indices).
#pragma once
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "snvc/vk/memory.hpp"

namespace snvc::vk {

class Context;
using Shape = std::vector<int64_t>;

std::string shape_str(const Shape& s);
int64_t numel(const Shape& s);

class Tensor {
 public:
  Tensor() = default;
  static Tensor create(Context& ctx, const Shape& shape, const std::string& name = "",
                       PoolKind pool = PoolKind::kActivations);
  // A tensor placed at a byte offset (multiple of the pool alignment) of an existing allocation (an arena).
  static Tensor in_allocation(std::shared_ptr<Allocation> a, uint64_t offset, const Shape& shape,
                              const std::string& name);
  bool valid() const { return alloc_ != nullptr; }
  const Shape& shape() const { return shape_; }
  int64_t dim(int i) const { return shape_.at(static_cast<size_t>(i < 0 ? i + static_cast<int>(shape_.size()) : i)); }
  int rank() const { return static_cast<int>(shape_.size()); }
  int64_t numel() const { return vk::numel(shape_); }
  uint64_t bytes() const { return static_cast<uint64_t>(numel()) * 4; }
  const std::string& name() const { return name_; }
  // Its bytes, rounded up to 16 (the allocation always has room) so RGBA32F views cover every element.
  Region region() const;
  // Elements [first, first + count) of the flat tensor.
  Region region(int64_t first, int64_t count) const;
  Tensor view(const Shape& shape) const;            // same number of elements
  Tensor slice0(int64_t first, int64_t count) const;  // leading-axis slice
  const std::shared_ptr<Allocation>& allocation() const { return alloc_; }

  void upload(Context& ctx, std::span<const float> data) const;
  void upload_words(Context& ctx, std::span<const uint32_t> data) const;
  std::vector<float> download(Context& ctx) const;
  void fill(Context& ctx, float v) const;

 private:
  std::shared_ptr<Allocation> alloc_;
  uint64_t offset_ = 0;  // bytes into the allocation
  Shape shape_;
  std::string name_;
};

}  // namespace snvc::vk
