// Shared helpers for tests that run on the Vulkan device (lavapipe in CI): one Context per test executable with
// the Khronos validation layer on when installed (any validation message fails the test), seeded random data
// (seed printed on failure), NaN-poisoned outputs, and the relative-norm error used as the tolerance.
#pragma once
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "snvc/vk/context.hpp"
#include "snvc/vk/tensor.hpp"

namespace snvc::test {

inline vk::ContextOptions test_options() {
  vk::ContextOptions o;
  const char* v = std::getenv("SNVC_VALIDATION");
  o.validation = (v && std::string(v) == "0") ? 0 : -2;  // -2: on when installed (resolved in context())
  o.persist_pipeline_cache = false;
  return o;
}

// Creates a context; validation on when the layer is installed unless SNVC_VALIDATION=0.
inline std::unique_ptr<vk::Context> make_context(vk::ContextOptions o = test_options()) {
  if (o.validation == -2) {
    o.validation = 1;
    try {
      return std::make_unique<vk::Context>(o);
    } catch (const std::exception&) {
      o.validation = 0;  // layer not installed
    }
  }
  return std::make_unique<vk::Context>(o);
}

inline vk::Context& context() {
  static std::unique_ptr<vk::Context> ctx = make_context();
  return *ctx;
}

// A fresh seed per run (time-based) unless SNVC_TEST_SEED is set; tests print it with SCOPED_TRACE.
inline uint32_t fresh_seed() {
  if (const char* s = std::getenv("SNVC_TEST_SEED")) return static_cast<uint32_t>(std::strtoul(s, nullptr, 10));
  return std::random_device{}();
}

inline std::vector<float> random_vector(std::mt19937& rng, size_t n, float lo = -1.0f, float hi = 1.0f) {
  std::uniform_real_distribution<float> d(lo, hi);
  std::vector<float> v(n);
  for (auto& x : v) x = d(rng);
  return v;
}

inline vk::Tensor upload(vk::Context& ctx, const vk::Shape& shape, const std::vector<float>& data,
                         const std::string& name = "input") {
  auto t = vk::Tensor::create(ctx, shape, name);
  t.upload(ctx, data);
  return t;
}

// An output tensor whose every element is NaN, so that an element the op forgets to write fails the check.
inline vk::Tensor poisoned(vk::Context& ctx, const vk::Shape& shape, const std::string& name = "output") {
  auto t = vk::Tensor::create(ctx, shape, name);
  t.fill(ctx, std::nanf(""));
  return t;
}

// ||got - want|| / max(||want||, tiny); NaN anywhere gives +inf.
inline double rel_err(const std::vector<float>& got, const std::vector<float>& want) {
  if (got.size() != want.size()) return INFINITY;
  double num = 0, den = 0;
  for (size_t i = 0; i < got.size(); ++i) {
    if (!std::isfinite(got[i])) return INFINITY;
    const double d = static_cast<double>(got[i]) - want[i];
    num += d * d;
    den += static_cast<double>(want[i]) * want[i];
  }
  return std::sqrt(num) / std::max(std::sqrt(den), 1e-30);
}

// Fails the current test if the validation layer reported anything since the last call.
inline void expect_no_validation_messages(vk::Context& ctx) {
  for (const auto& m : ctx.take_validation_messages()) ADD_FAILURE() << "Vulkan validation: " << m;
}

}  // namespace snvc::test
