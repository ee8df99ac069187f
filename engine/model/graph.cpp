#include "snvc/model/graph.hpp"

#include <algorithm>

#include "snvc/error.hpp"
#include "snvc/vk/context.hpp"

namespace snvc::model {

Graph::Id Graph::value(const vk::Shape& shape, const std::string& name) {
  Value v;
  v.shape = shape;
  v.name = name;
  v.bytes = (static_cast<uint64_t>(vk::numel(shape)) * 4 + 255) / 256 * 256;
  values_.push_back(std::move(v));
  return static_cast<Id>(values_.size() - 1);
}

Graph::Id Graph::external(const vk::Tensor& t) {
  Value v;
  v.shape = t.shape();
  v.name = t.name();
  v.external = true;
  v.tensor = t;
  values_.push_back(std::move(v));
  return static_cast<Id>(values_.size() - 1);
}

Graph::Id Graph::alias(Id base, const vk::Shape& shape, const std::string& name) {
  while (values_.at(static_cast<size_t>(base)).alias_of >= 0) base = values_[static_cast<size_t>(base)].alias_of;
  if (vk::numel(shape) != vk::numel(values_.at(static_cast<size_t>(base)).shape))
    throw Error("graph: alias '" + name + "' " + vk::shape_str(shape) + " does not match its base's size");
  Value v;
  v.shape = shape;
  v.name = name;
  v.alias_of = base;
  v.external = values_[static_cast<size_t>(base)].external;
  values_.push_back(std::move(v));
  return static_cast<Id>(values_.size() - 1);
}

Graph::Id Graph::slice0(Id base, int64_t first, int64_t count, const std::string& name) {
  const Value& b = values_.at(static_cast<size_t>(base));
  if (b.alias_of >= 0) throw Error("graph: slice0 '" + name + "' of a view is not supported");
  if (first < 0 || count < 1 || first + count > b.shape.at(0))
    throw Error("graph: slice0 '" + name + "' [" + std::to_string(first) + ", " + std::to_string(first + count) +
                ") is outside " + vk::shape_str(b.shape));
  Value v;
  v.shape = b.shape;
  v.shape[0] = count;
  v.name = name;
  v.alias_of = base;
  v.slice_first = first, v.slice_count = count;
  v.external = b.external;
  values_.push_back(std::move(v));
  return static_cast<Id>(values_.size() - 1);
}

void Graph::pin(Id v) {
  auto& val = values_.at(static_cast<size_t>(v));
  values_.at(static_cast<size_t>(val.alias_of >= 0 ? val.alias_of : v)).pinned = true;
}

void Graph::step(std::vector<Id> reads, std::vector<Id> writes, std::function<void(vk::Recorder&)> record) {
  if (built_) throw Error("Graph::step after build");
  const int s = static_cast<int>(steps_.size());
  auto base = [this](Id id) {
    const Id a = values_.at(static_cast<size_t>(id)).alias_of;
    return a >= 0 ? a : id;
  };
  for (Id id : reads) {
    auto& v = values_.at(static_cast<size_t>(base(id)));
    if (!v.external && v.first < 0) throw Error("graph: value '" + v.name + "' is read before it is written");
    v.last = s;
  }
  for (Id id : writes) {
    auto& v = values_.at(static_cast<size_t>(base(id)));
    if (v.first < 0) v.first = s;
    v.last = std::max(v.last, s);
  }
  steps_.push_back({std::move(reads), std::move(writes), std::move(record)});
}

uint64_t Graph::unshared_bytes() const {
  uint64_t b = 0;
  for (const auto& v : values_)
    if (!v.external && v.alias_of < 0) b += v.bytes;
  return b;
}

Graph::Peak Graph::peak() const {
  Peak best;
  for (int st = 0; st < static_cast<int>(steps_.size()); ++st) {
    uint64_t sum = 0;
    for (const auto& v : values_)
      if (!v.external && v.alias_of < 0 && v.first <= st && st <= (v.pinned ? static_cast<int>(steps_.size()) : v.last))
        sum += v.bytes;
    if (sum > best.bytes) best.bytes = sum, best.step = st;
  }
  for (const auto& v : values_)
    if (!v.external && v.alias_of < 0 && v.first <= best.step &&
        best.step <= (v.pinned ? static_cast<int>(steps_.size()) : v.last))
      best.live.push_back({v.name, v.bytes});
  std::sort(best.live.begin(), best.live.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
  return best;
}

void Graph::build(vk::Recorder& rec) {
  if (built_) throw Error("Graph::build called twice");
  built_ = true;
  const int end = static_cast<int>(steps_.size());
  std::vector<size_t> order;
  for (size_t i = 0; i < values_.size(); ++i) {
    auto& v = values_[i];
    if (v.external || v.alias_of >= 0) continue;
    if (v.first < 0) throw Error("graph: value '" + v.name + "' is never written");
    if (v.pinned) v.last = end;
    order.push_back(i);
  }
  // Greedy placement: each value at the lowest offset that overlaps no placed value alive at the same time.
  // Two orders (largest first; by first use, larger first on ties); the smaller arena wins.
  auto place = [&](const std::vector<size_t>& ord, std::vector<uint64_t>& offset) {
    uint64_t total = 0;
    std::vector<size_t> placed;
    for (size_t i : ord) {
      const auto& v = values_[i];
      std::vector<std::pair<uint64_t, uint64_t>> busy;
      for (size_t j : placed) {
        const auto& u = values_[j];
        if (u.first <= v.last && v.first <= u.last) busy.push_back({offset[j], offset[j] + u.bytes});
      }
      std::sort(busy.begin(), busy.end());
      uint64_t off = 0;
      for (const auto& [b, e] : busy) {
        if (off + v.bytes <= b) break;
        off = std::max(off, e);
      }
      offset[i] = off;
      total = std::max(total, off + v.bytes);
      placed.push_back(i);
    }
    return total;
  };
  std::vector<size_t> by_size = order, by_time = order;
  std::sort(by_size.begin(), by_size.end(), [&](size_t a, size_t b) {
    return values_[a].bytes != values_[b].bytes ? values_[a].bytes > values_[b].bytes : a < b;
  });
  std::sort(by_time.begin(), by_time.end(), [&](size_t a, size_t b) {
    const auto &x = values_[a], &y = values_[b];
    return x.first != y.first ? x.first < y.first : (x.bytes != y.bytes ? x.bytes > y.bytes : a < b);
  });
  std::vector<uint64_t> off_size(values_.size(), 0), off_time(values_.size(), 0);
  const uint64_t a_size = place(by_size, off_size), a_time = place(by_time, off_time);
  const auto& chosen = a_size <= a_time ? off_size : off_time;
  arena_bytes_ = std::min(a_size, a_time);
  for (size_t i : order) values_[i].offset = chosen[i];
  if (arena_bytes_ > 0) {
    arena_ = ctx_.pools().allocate(vk::PoolKind::kActivations, arena_bytes_, "activation arena");
    rec.keep(arena_);
  }
  for (size_t i : order) {
    auto& v = values_[i];
    v.tensor = vk::Tensor::in_allocation(arena_, v.offset, v.shape, v.name);
  }
  for (auto& v : values_)
    if (v.alias_of >= 0) {
      const vk::Tensor& b = values_[static_cast<size_t>(v.alias_of)].tensor;
      v.tensor = v.slice_first >= 0 ? b.slice0(v.slice_first, v.slice_count) : b.view(v.shape);
    }
  for (auto& s : steps_) s.record(rec);
}

const vk::Tensor& Graph::t(Id v) const {
  const auto& val = values_.at(static_cast<size_t>(v));
  if (!val.tensor.valid()) throw Error("graph: tensor '" + val.name + "' requested before build");
  return val.tensor;
}

}  // namespace snvc::model
