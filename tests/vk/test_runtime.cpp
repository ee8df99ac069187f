// The Vulkan runtime: device choice, memory pools, staging path, hazard-tracked barriers, timestamps,
// bound-range limits, pipeline cache, and that the validation layer's messages reach the tests.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <unistd.h>

#include "common/vk_test.hpp"
#include "snvc/error.hpp"
#include "snvc/ops/conv.hpp"

using namespace snvc;

namespace {

ops::Conv identity_conv(vk::Context& ctx, int c) {
  ops::ConvParams p;
  p.dims = 2, p.cin = c, p.cout = c;
  std::vector<float> w(static_cast<size_t>(c) * c, 0.0f);
  for (int i = 0; i < c; ++i) w[static_cast<size_t>(i) * c + i] = 1.0f;
  return ops::Conv(ctx, p, ops::ConvWeights{w, {}, {}, {}}, "identity");
}

}  // namespace

TEST(Runtime, EnumeratesAndPicksDevices) {
  const auto devs = vk::Context::enumerate();
  ASSERT_FALSE(devs.empty());
  for (const auto& d : devs) {
    EXPECT_FALSE(d.name.empty());
    EXPECT_GT(d.max_storage_buffer_range, 0u);
    EXPECT_GT(d.subgroup_size, 0u);
  }
  vk::ContextOptions o = test::test_options();
  o.validation = 0;
  o.device = "0";
  EXPECT_EQ(vk::Context(o).info().index, 0u);
  o.device = devs[0].name.substr(0, 4);
  EXPECT_NE(vk::Context(o).info().name.find(o.device), std::string::npos);
  o.device = "no-such-device-name";
  try {
    vk::Context c(o);
    ADD_FAILURE() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("matches no device"), std::string::npos) << e.what();
  }
  o.device = std::to_string(devs.size());
  EXPECT_THROW(vk::Context{o}, Error);
}

TEST(Runtime, ValidationMessagesReachTheTests) {
  auto& ctx = test::context();
  if (!ctx.validation_enabled()) GTEST_SKIP() << "VK_LAYER_KHRONOS_validation not installed";
  // A buffer of size 0 is invalid usage: the layer must report it.
  VkBufferCreateInfo bi{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  bi.size = 0;
  bi.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
  VkBuffer b = VK_NULL_HANDLE;
  vkCreateBuffer(ctx.device(), &bi, nullptr, &b);
  if (b) vkDestroyBuffer(ctx.device(), b, nullptr);
  EXPECT_FALSE(ctx.take_validation_messages().empty());
}

TEST(Runtime, PoolsSubAllocateAndReuse) {
  auto& ctx = test::context();
  vk::Tensor::create(ctx, {1}, "first block");  // the pool holds at least one block from here on
  const auto before = ctx.pools().stats(vk::PoolKind::kActivations);
  {
    auto a = vk::Tensor::create(ctx, {1000}, "a");
    auto b = vk::Tensor::create(ctx, {3}, "b");
    EXPECT_EQ(a.region().buffer, b.region().buffer);  // one block
    EXPECT_FALSE(a.region().overlaps(b.region()));
    EXPECT_EQ(a.region().offset % ctx.pools().alignment(), 0u);
    EXPECT_EQ(b.region().offset % ctx.pools().alignment(), 0u);
  }
  const auto after = ctx.pools().stats(vk::PoolKind::kActivations);
  EXPECT_EQ(after.used_bytes, before.used_bytes);
  EXPECT_EQ(after.blocks, before.blocks);
  std::vector<float> v{1, 2, 3, 4, 5};
  auto t = test::upload(ctx, {5}, v);
  EXPECT_EQ(t.download(ctx), v);
  EXPECT_EQ(t.view({1, 5}).download(ctx), v);
  EXPECT_THROW(t.view({2, 3}), Error);
  EXPECT_THROW(t.upload(ctx, std::vector<float>(4)), Error);
}

TEST(Runtime, StagingPathWhenMemoryIsNotHostVisible) {
  vk::ContextOptions o = test::test_options();
  o.force_staging = true;
  auto ctx = test::make_context(o);
  EXPECT_FALSE(ctx->pools().device_is_host_visible());
  auto conv = identity_conv(*ctx, 5);
  std::mt19937 rng(3);
  auto x = test::random_vector(rng, 5 * 7 * 9);
  auto in = test::upload(*ctx, {1, 5, 7, 9}, x);
  EXPECT_EQ(in.region().mapped, nullptr);
  auto out = test::poisoned(*ctx, {1, 5, 7, 9});
  vk::Recorder rec(*ctx);
  conv.record(rec, in, out);
  rec.submit_and_wait();
  EXPECT_EQ(out.download(*ctx), x);
  test::expect_no_validation_messages(*ctx);
}

TEST(Runtime, BarriersOnlyWhereNeeded) {
  auto& ctx = test::context();
  auto conv = identity_conv(ctx, 4);
  auto a = test::upload(ctx, {1, 4, 3, 3}, std::vector<float>(36, 1.0f));
  auto b = vk::Tensor::create(ctx, {1, 4, 3, 3});
  auto c = vk::Tensor::create(ctx, {1, 4, 3, 3});
  vk::Recorder rec(ctx);
  conv.record(rec, a, b);  // pack(a) -> barrier -> conv -> b
  const size_t one = rec.barriers();
  EXPECT_EQ(one, 1u);
  conv.record(rec, b, c);  // reads b (written): barrier; its scratch is fresh memory, so pack->conv needs one more
  EXPECT_EQ(rec.barriers(), one + 2);
  rec.submit_and_wait();
  EXPECT_EQ(c.download(ctx), std::vector<float>(36, 1.0f));
  test::expect_no_validation_messages(ctx);
}

TEST(Runtime, TimestampsPerDispatch) {
  vk::ContextOptions o = test::test_options();
  o.timestamps = true;
  auto ctx = test::make_context(o);
  if (!ctx->info().timestamps) GTEST_SKIP() << "device has no timestamps";
  auto conv = identity_conv(*ctx, 8);
  auto in = test::upload(*ctx, {1, 8, 16, 16}, std::vector<float>(8 * 256, 2.0f));
  auto out = vk::Tensor::create(*ctx, {1, 8, 16, 16});
  vk::Recorder rec(*ctx);
  conv.record(rec, in, out);
  rec.submit_and_wait();
  ASSERT_EQ(rec.timings().size(), rec.dispatches());
  for (const auto& t : rec.timings()) {
    EXPECT_GE(t.ms, 0.0);
    EXPECT_LT(t.ms, 10000.0);
  }
  EXPECT_EQ(rec.timings().back().label, "identity");
  rec.submit_and_wait();  // replay: timings refreshed
  EXPECT_EQ(rec.timings().size(), rec.dispatches());
  test::expect_no_validation_messages(*ctx);
}

TEST(Runtime, SplitsBindingsAboveTheLimitBySampleThenByRows) {
  vk::ContextOptions o = test::test_options();
  o.max_bind_range = 64 << 10;  // 64 KiB: one sample of 1x8x24x24 (18 KiB) fits, a batch of 8 does not
  auto ctx = test::make_context(o);
  EXPECT_EQ(ctx->max_bind_range(), 64u << 10);
  auto conv = identity_conv(*ctx, 8);
  std::mt19937 rng(5);
  auto x = test::random_vector(rng, 8 * 8 * 24 * 24);
  auto in = test::upload(*ctx, {8, 8, 24, 24}, x);
  auto out = test::poisoned(*ctx, {8, 8, 24, 24});
  vk::Recorder rec(*ctx);
  conv.record(rec, in, out);
  EXPECT_GT(rec.dispatches(), 2u);  // split into several sample ranges
  rec.submit_and_wait();
  EXPECT_EQ(out.download(*ctx), x);
  // One sample above the limit (8 x 64 x 64 floats = 128 KiB) is split along its rows (ops/conv.hpp).
  auto bx = test::random_vector(rng, 8 * 64 * 64);
  auto big = test::upload(*ctx, {1, 8, 64, 64}, bx);
  auto big_out = test::poisoned(*ctx, {1, 8, 64, 64});
  vk::Recorder rec2(*ctx);
  conv.record(rec2, big, big_out);
  EXPECT_GT(rec2.dispatches(), 2u);
  rec2.submit_and_wait();
  EXPECT_EQ(big_out.download(*ctx), bx);
  // Not even one row of one channel block fits (5000 RGBA texels = 78 KiB): an error naming the layer, not a
  // silent out-of-range binding.
  auto wide = vk::Tensor::create(*ctx, {1, 8, 2, 5000});
  auto wide_out = vk::Tensor::create(*ctx, {1, 8, 2, 5000});
  vk::Recorder rec3(*ctx);
  try {
    conv.record(rec3, wide, wide_out);
    ADD_FAILURE() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("identity"), std::string::npos) << e.what();
  }
  test::expect_no_validation_messages(*ctx);
}

TEST(Runtime, PipelinesAreCreatedOnceAndTheCacheIsPersisted) {
  const std::string dir = ::testing::TempDir() + "snvc_cache_" + std::to_string(::getpid());
  setenv("XDG_CACHE_HOME", dir.c_str(), 1);
  vk::ContextOptions o = test::test_options();
  o.persist_pipeline_cache = true;
  std::string file;
  {
    auto ctx = test::make_context(o);
    auto conv = identity_conv(*ctx, 4);
    auto in = vk::Tensor::create(*ctx, {1, 4, 5, 5});
    auto out = vk::Tensor::create(*ctx, {1, 4, 5, 5});
    vk::Recorder rec(*ctx);
    conv.record(rec, in, out);
    const size_t n = ctx->pipelines().size();
    conv.record(rec, in, out);
    EXPECT_EQ(ctx->pipelines().size(), n);  // cached, not re-created
    file = ctx->pipelines().cache_file();
  }
  EXPECT_TRUE(std::ifstream(file).good()) << file;
  {
    auto ctx = test::make_context(o);
    EXPECT_GT(ctx->pipelines().loaded_bytes(), 0u);
  }
  unsetenv("XDG_CACHE_HOME");
}

TEST(Runtime, OutOfMemoryIsAClearError) {
  auto& ctx = test::context();
  try {
    vk::Tensor::create(ctx, {int64_t{1} << 40}, "huge");  // 4 TiB
    ADD_FAILURE() << "expected an error";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_TRUE(m.find("out of device memory") != std::string::npos || m.find("vkAllocateMemory") != std::string::npos ||
                m.find("vkCreateBuffer") != std::string::npos)
        << m;
    EXPECT_NE(m.find("huge"), std::string::npos) << m;
  }
  ctx.take_validation_messages();  // the layer may warn about the size itself; that is the point of the test
  auto t = vk::Tensor::create(ctx, {16}, "after");  // the context is still usable
  t.fill(ctx, 1.0f);
  EXPECT_EQ(t.download(ctx), std::vector<float>(16, 1.0f));
}
