// Random tests draw a fresh seed per run unless SNVC_TEST_SEED is set (to replay a failure); they print it with
// SCOPED_TRACE.
#pragma once
#include <cstdint>
#include <cstdlib>
#include <random>

namespace test {

inline uint32_t fresh_seed() {
  if (const char* s = std::getenv("SNVC_TEST_SEED")) return static_cast<uint32_t>(std::strtoul(s, nullptr, 10));
  return std::random_device{}();
}

}  // namespace test
