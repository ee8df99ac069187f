#include "snvc/model/safetensors.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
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
  // A folder "opens" as a stream whose size is -1, and a FIFO blocks forever: only regular files are read.
  std::error_code ec;
  const auto st = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(st)) throw Error(path + ": cannot open weight file (no such file)");
  if (std::filesystem::is_directory(st)) throw Error(path + ": is a folder, not a weight file");
  if (!std::filesystem::is_regular_file(st)) throw Error(path + ": is not a regular file (a pipe or a device?)");
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw Error(path + ": cannot open weight file");
  const std::streamoff end = in.tellg();
  if (end < 0) throw Error(path + ": cannot determine the file's size");
  const auto size = static_cast<uint64_t>(end);
  if (size < 8) throw Error(path + ": not a safetensors file (" + std::to_string(size) + " bytes)");
  in.seekg(0);
  std::vector<uint8_t> bytes(size);
  if (!in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(size)))
    throw Error(path + ": read error");
  return parse(std::move(bytes), path);
}

namespace {

// A non-negative integer JSON value (rejects 3.5, -1, "3", true).
uint64_t json_uint(const nlohmann::json& v, const std::string& what) {
  if (!v.is_number_integer() || (v.is_number_integer() && !v.is_number_unsigned() && v.get<int64_t>() < 0))
    throw Error(what + " must be a non-negative integer, found " + v.dump());
  return v.get<uint64_t>();
}

}  // namespace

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
  // The format's header: one JSON object, padded with spaces (0x20) only.
  const auto hbegin = bytes.begin() + 8, hend = bytes.begin() + 8 + static_cast<long>(n);
  if (n == 0 || *hbegin != '{') throw Error(where + ": header does not start with '{'");
  if (std::find(hbegin, hend, uint8_t{0}) != hend) throw Error(where + ": header contains a NUL byte");
  auto last = hend;
  while (last != hbegin && *(last - 1) == ' ') --last;
  nlohmann::json j;
  std::string duplicate;
  std::set<std::string> names;
  try {
    // The callback sees every object key with its depth: a repeated top-level name would otherwise silently
    // replace the first (nlohmann keeps the last).
    j = nlohmann::json::parse(hbegin, last, [&](int depth, nlohmann::json::parse_event_t ev, nlohmann::json& key) {
      if (depth > 4) throw Error("nested deeper than the format allows");
      if (ev == nlohmann::json::parse_event_t::key && depth == 1 && !names.insert(key.get<std::string>()).second &&
          duplicate.empty())
        duplicate = key.get<std::string>();
      return true;
    });
  } catch (const Error& e) {
    throw Error(where + ": header " + e.what());
  } catch (const std::exception& e) {
    throw Error(where + ": header is not valid JSON: " + e.what());
  }
  if (!j.is_object()) throw Error(where + ": header is not a JSON object");
  // JSON itself allows trailing tabs and newlines; the format pads with spaces only.
  if (*(last - 1) != '}') throw Error(where + ": header is followed by padding other than spaces");
  if (!duplicate.empty()) throw Error(where + ": tensor '" + duplicate + "' appears twice in the header");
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
    if (e.size() != 3) throw Error(at + ": entry has keys other than dtype, shape and data_offsets");
    TensorInfo ti;
    const auto& dt = e.at("dtype");
    const auto& sh = e.at("shape");
    const auto& off = e.at("data_offsets");
    if (!dt.is_string()) throw Error(at + ": dtype must be a string");
    ti.dtype = dt.get<std::string>();
    if (!sh.is_array()) throw Error(at + ": shape must be an array");
    if (!off.is_array() || off.size() != 2) throw Error(at + ": data_offsets must be an array of 2 integers");
    const int eb = dtype_bytes(ti.dtype);
    if (!eb) throw Error(at + ": unknown dtype " + ti.dtype);
    // The byte count is overflow-checked: a [2^62] F32 shape must not wrap around to a 0-byte range.
    uint64_t elems = 1;
    for (const auto& dv : sh) {
      const uint64_t d = json_uint(dv, at + ": a dimension");
      if (d > 0 && elems > std::numeric_limits<uint64_t>::max() / static_cast<uint64_t>(eb) / d)
        throw Error(at + ": shape " + sh.dump() + " is too large");
      elems *= d;
      ti.shape.push_back(static_cast<int64_t>(d));
    }
    if (elems > static_cast<uint64_t>(std::numeric_limits<int64_t>::max()))
      throw Error(at + ": shape " + sh.dump() + " is too large");
    ti.begin = json_uint(off[0], at + ": data_offsets[0]");
    ti.end = json_uint(off[1], at + ": data_offsets[1]");
    if (ti.end < ti.begin || ti.end > data_size)
      throw Error(at + ": data_offsets [" + std::to_string(ti.begin) + ", " + std::to_string(ti.end) +
                  ") lie outside the " + std::to_string(data_size) + "-byte data section (truncated file?)");
    if (ti.end - ti.begin != elems * static_cast<uint64_t>(eb))
      throw Error(at + ": " + std::to_string(ti.end - ti.begin) + " bytes for " + std::to_string(elems) + " x " +
                  ti.dtype + " values");
    ranges.push_back({{ti.begin, ti.end}, name});
    st.tensors_[name] = ti;
  }
  // The tensors tile the data section: in offset order, each starts where the previous ended, from 0 to its end.
  std::sort(ranges.begin(), ranges.end());
  uint64_t pos = 0;
  for (size_t i = 0; i < ranges.size(); ++i) {
    const auto& [r, name] = ranges[i];
    if (r.first < pos)
      throw Error(where + ": tensors '" + ranges[i - 1].second + "' and '" + name + "' overlap");
    if (r.first > pos)
      throw Error(where + ": " + std::to_string(r.first - pos) + " unused bytes before tensor '" + name +
                  "' in the data section");
    pos = r.second;
  }
  if (pos != data_size)
    throw Error(where + ": " + std::to_string(data_size - pos) + " bytes after the last tensor (the data section is " +
                std::to_string(data_size) + " bytes)");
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
