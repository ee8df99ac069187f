#include "snvc/model/safetensors.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>

#include "snvc/error.hpp"
#include "snvc/util/file_io.hpp"

namespace snvc::model {

namespace {

int dtype_bytes(const std::string& d) {
  static const std::map<std::string, int> sizes = {{"F64", 8}, {"F32", 4}, {"F16", 2}, {"BF16", 2}, {"I64", 8},
                                                   {"I32", 4}, {"I16", 2}, {"I8", 1},  {"U8", 1},   {"BOOL", 1},
                                                   {"U16", 2}, {"U32", 4}, {"U64", 8}};
  auto it = sizes.find(d);
  return it == sizes.end() ? 0 : it->second;
}

}  // namespace

int64_t TensorInfo::numel() const {
  int64_t n = 1;
  for (auto d : shape) n *= d;
  return n;
}

SafeTensors SafeTensors::read(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw Error(path + ": cannot open weight file");
  const auto size = static_cast<uint64_t>(in.tellg());
  in.seekg(0);
  std::vector<uint8_t> bytes(size);
  if (size && !in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(size)))
    throw Error(path + ": read error");
  return parse(std::move(bytes), path);
}

SafeTensors SafeTensors::parse(std::vector<uint8_t> bytes, const std::string& where) {
  SafeTensors st;
  st.path_ = where;
  if (bytes.size() < 8) throw Error(where + ": not a safetensors file (" + std::to_string(bytes.size()) + " bytes)");
  uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | bytes[static_cast<size_t>(i)];
  if (n > kMaxHeaderBytes) throw Error(where + ": header length " + std::to_string(n) + " exceeds the 100 MiB limit");
  if (n > bytes.size() - 8)
    throw Error(where + ": truncated: header of " + std::to_string(n) + " bytes but the file has " +
                std::to_string(bytes.size()));
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(bytes.begin() + 8, bytes.begin() + 8 + static_cast<long>(n));
  } catch (const std::exception& e) {
    throw Error(where + ": header is not valid JSON: " + e.what());
  }
  if (!j.is_object()) throw Error(where + ": header is not a JSON object");
  st.data_start_ = 8 + n;
  const uint64_t data_size = bytes.size() - st.data_start_;
  std::vector<std::pair<std::pair<uint64_t, uint64_t>, std::string>> ranges;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string name = it.key();
    if (name == "__metadata__") {
      if (!it->is_object()) throw Error(where + ": __metadata__ is not an object");
      for (auto m = it->begin(); m != it->end(); ++m) {
        if (!m->is_string()) throw Error(where + ": __metadata__ value \"" + m.key() + "\" is not a string");
        st.metadata_[m.key()] = m->get<std::string>();
      }
      continue;
    }
    const auto& e = *it;
    const std::string at = where + ": tensor '" + name + "'";
    if (!e.is_object() || !e.contains("dtype") || !e.contains("shape") || !e.contains("data_offsets"))
      throw Error(at + ": entry needs dtype, shape and data_offsets");
    TensorInfo ti;
    try {
      ti.dtype = e.at("dtype").get<std::string>();
      ti.shape = e.at("shape").get<std::vector<int64_t>>();
      auto off = e.at("data_offsets").get<std::vector<uint64_t>>();
      if (off.size() != 2) throw Error("data_offsets must have 2 entries");
      ti.begin = off[0], ti.end = off[1];
    } catch (const Error& x) {
      throw Error(at + ": " + x.what());
    } catch (const std::exception& x) {
      throw Error(at + ": malformed entry: " + x.what());
    }
    const int eb = dtype_bytes(ti.dtype);
    if (!eb) throw Error(at + ": unknown dtype " + ti.dtype);
    uint64_t elems = 1;
    for (auto d : ti.shape) {
      if (d < 0) throw Error(at + ": negative dimension");
      if (d > 0 && elems > (uint64_t{1} << 62) / static_cast<uint64_t>(d)) throw Error(at + ": shape too large");
      elems *= static_cast<uint64_t>(d);
    }
    if (ti.end < ti.begin || ti.end > data_size)
      throw Error(at + ": data_offsets [" + std::to_string(ti.begin) + ", " + std::to_string(ti.end) +
                  ") lie outside the " + std::to_string(data_size) + "-byte data section (truncated file?)");
    if (ti.end - ti.begin != elems * static_cast<uint64_t>(eb))
      throw Error(at + ": " + std::to_string(ti.end - ti.begin) + " bytes for " + std::to_string(elems) + " x " +
                  ti.dtype + " values");
    ranges.push_back({{ti.begin, ti.end}, name});
    st.tensors_[name] = ti;
  }
  std::sort(ranges.begin(), ranges.end());
  for (size_t i = 1; i < ranges.size(); ++i)
    if (ranges[i].first.first < ranges[i - 1].first.second)
      throw Error(where + ": tensors '" + ranges[i - 1].second + "' and '" + ranges[i].second + "' overlap");
  st.bytes_ = std::move(bytes);
  return st;
}

const TensorInfo& SafeTensors::info(const std::string& name) const {
  auto it = tensors_.find(name);
  if (it == tensors_.end()) throw Error(path_ + ": missing tensor '" + name + "'");
  return it->second;
}

std::vector<float> SafeTensors::floats(const std::string& name) const {
  const auto& ti = info(name);
  if (ti.dtype != "F32") throw Error(path_ + ": tensor '" + name + "' is " + ti.dtype + ", expected F32");
  std::vector<float> v(static_cast<size_t>(ti.numel()));
  if (!v.empty()) std::memcpy(v.data(), bytes_.data() + data_start_ + ti.begin, v.size() * 4);  // little-endian host
  for (size_t i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i]))
      throw Error(path_ + ": tensor '" + name + "' holds a non-finite value at flat index " + std::to_string(i));
  return v;
}

void write_safetensors(const std::string& path, const std::map<std::string, NamedTensor>& tensors,
                       const std::map<std::string, std::string>& metadata) {
  nlohmann::json h = nlohmann::json::object();
  uint64_t off = 0;
  for (const auto& [name, t] : tensors) {
    int64_t n = 1;
    for (auto d : t.shape) n *= d;
    if (n != static_cast<int64_t>(t.values.size())) throw Error("write_safetensors: '" + name + "' shape/size mismatch");
    h[name] = {{"dtype", "F32"}, {"shape", t.shape}, {"data_offsets", {off, off + t.values.size() * 4}}};
    off += t.values.size() * 4;
  }
  if (!metadata.empty()) h["__metadata__"] = metadata;
  std::string header = h.dump();
  header.append((8 - header.size() % 8) % 8, ' ');  // align the data section to 8 bytes
  std::string out(8, '\0');
  const uint64_t n = header.size();
  for (int i = 0; i < 8; ++i) out[static_cast<size_t>(i)] = static_cast<char>((n >> (8 * i)) & 0xff);
  out += header;
  for (const auto& [name, t] : tensors) out.append(reinterpret_cast<const char*>(t.values.data()), t.values.size() * 4);
  util::write_atomically(path, out);
}

}  // namespace snvc::model
