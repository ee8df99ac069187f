// Helpers shared by the ops tests beyond tests/common/vk_test.hpp.
#pragma once
#include <memory>

#include "common/vk_test.hpp"

namespace snvc::test {

// A second context whose bindable range is lowered to 64 KiB (16384 R32F texels), so that the ops' dispatch
// splitting runs on small tensors.
inline vk::Context& small_bind_context() {
  static std::unique_ptr<vk::Context> ctx = [] {
    vk::ContextOptions o = test_options();
    o.max_bind_range = 64 * 1024;
    o.pool_block_bytes = 16ull << 20;
    return make_context(o);
  }();
  return *ctx;
}

inline std::string seed_note(uint32_t seed) {
  return "seed " + std::to_string(seed) + " (rerun with SNVC_TEST_SEED)";
}

}  // namespace snvc::test
