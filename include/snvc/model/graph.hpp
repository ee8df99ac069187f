// The scheduler: a network is a list of steps over named values. After the whole list is known, every
// activation gets an offset in one arena by lifetime (first write .. last read; values whose lifetimes do not
// overlap share memory), then all steps are recorded into one command buffer, once, and replayed per batch.
// The recorder's hazard tracking puts a barrier wherever reused memory could race.
#pragma once
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "snvc/vk/recorder.hpp"
#include "snvc/vk/tensor.hpp"

namespace snvc::model {

// What one convolution layer of a built network costs, keyed by its dispatch label (bench's per-layer table).
struct LayerCost {
  double macs = 0;    // multiply-accumulates of one batch (ops::conv_macs)
  std::string shape;  // e.g. "conv3d 7x7x7 s1 32->16 on 16x32x48 (x16)": kind, kernel, stride, channels, input extent (x batch)
};

class Graph {
 public:
  using Id = int;
  explicit Graph(vk::Context& ctx) : ctx_(ctx) {}

  // An activation living in the arena.
  Id value(const vk::Shape& shape, const std::string& name);
  // A tensor owned outside the arena (inputs, outputs, constants): always live.
  Id external(const vk::Tensor& t);
  // The same memory as `base` seen with another shape (same element count), e.g. the BEV view.
  Id alias(Id base, const vk::Shape& shape, const std::string& name);
  // Samples [first, first + count) of `base` along its leading axis (a view; reads and writes go to the base).
  Id slice0(Id base, int64_t first, int64_t count, const std::string& name);
  // Keeps an arena value alive to the end (so it can be read after the run).
  void pin(Id v);
  const vk::Shape& shape(Id v) const { return values_.at(static_cast<size_t>(v)).shape; }
  const std::string& name(Id v) const { return values_.at(static_cast<size_t>(v)).name; }

  // A step: reads and writes name the values it touches; `record` runs after planning with t(id) available.
  void step(std::vector<Id> reads, std::vector<Id> writes, std::function<void(vk::Recorder&)> record);

  // Assigns arena offsets and records every step. Call once.
  void build(vk::Recorder& rec);
  // The tensor of a value (valid after build()).
  const vk::Tensor& t(Id v) const;
  uint64_t arena_bytes() const { return arena_bytes_; }
  // Sum of all activation sizes: what the arena would need without reuse.
  uint64_t unshared_bytes() const;
  // The step where the most activation bytes are alive, and those values (name, bytes), largest first: the lower
  // bound for any placement (the arena may exceed it by fragmentation).
  struct Peak {
    uint64_t bytes = 0;
    int step = -1;
    std::vector<std::pair<std::string, uint64_t>> live;
  };
  Peak peak() const;

 private:
  struct Value {
    vk::Shape shape;
    std::string name;
    bool external = false, pinned = false;
    Id alias_of = -1;
    int64_t slice_first = -1, slice_count = 0;  // a slice0 view of the alias base
    int first = -1, last = -1;
    uint64_t offset = 0, bytes = 0;
    vk::Tensor tensor;
  };
  struct Step {
    std::vector<Id> reads, writes;
    std::function<void(vk::Recorder&)> record;
  };
  vk::Context& ctx_;
  std::vector<Value> values_;
  std::vector<Step> steps_;
  std::shared_ptr<vk::Allocation> arena_;
  uint64_t arena_bytes_ = 0;
  bool built_ = false;
};

}  // namespace snvc::model
