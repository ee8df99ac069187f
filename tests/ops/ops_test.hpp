// Helpers shared by the ops tests beyond tests/common/vk_test.hpp.
#pragma once
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "common/vk_test.hpp"
#include "snvc/error.hpp"

namespace snvc::test {

// The source tree the fixtures are read from: $SNVC_SOURCE_DIR when set (the GPU kit runs this binary in a copy
// of the tree elsewhere, tools/device/gpu_bench.sh), else the tree it was built from.
inline std::string source_dir() {
  const char* s = std::getenv("SNVC_SOURCE_DIR");
  return s && *s ? std::string(s) : std::string(SNVC_SOURCE_DIR);
}

// A context whose binding limits are lowered (0: the device's): `bind` for every binding, `storage` for storage
// buffers only.
inline std::unique_ptr<vk::Context> limited_context(uint64_t bind, uint64_t storage) {
  vk::ContextOptions o = test_options();
  o.max_bind_range = bind;
  o.max_storage_range = storage;
  o.pool_block_bytes = 16ull << 20;
  return make_context(o);
}

// A context whose storage-buffer range alone is lowered to 64 KiB (texel buffers keep the device's reach).
inline vk::Context& small_storage_context() {
  static std::unique_ptr<vk::Context> ctx = limited_context(0, 64 * 1024);
  return *ctx;
}

// A second context whose bindable range is lowered to 64 KiB (16384 R32F texels), so that the ops' dispatch
// splitting runs on small tensors.
inline vk::Context& small_bind_context() {
  static std::unique_ptr<vk::Context> ctx = limited_context(64 * 1024, 0);
  return *ctx;
}

// A PyTorch-made fixture of tools/fixtures/*.py: one tensor per line, "name d0xd1x... : v0 v1 ...".
struct FixtureTensor {
  vk::Shape shape;
  std::vector<float> values;
};

inline std::map<std::string, FixtureTensor> read_fixture(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw Error("cannot open fixture " + path);
  std::map<std::string, FixtureTensor> t;
  std::string line;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    std::string name, dims, colon;
    s >> name >> dims >> colon;
    auto& ft = t[name];
    std::istringstream d(dims);
    std::string part;
    while (std::getline(d, part, 'x')) ft.shape.push_back(std::stoll(part));
    float v;
    while (s >> v) ft.values.push_back(v);
  }
  return t;
}

// The same, values only.
inline std::map<std::string, std::vector<float>> read_fixture_values(const std::string& path) {
  std::map<std::string, std::vector<float>> out;
  for (auto& [k, v] : read_fixture(path)) out[k] = std::move(v.values);
  return out;
}

inline std::string seed_note(uint32_t seed) {
  return "seed " + std::to_string(seed) + " (rerun with SNVC_TEST_SEED)";
}

}  // namespace snvc::test
