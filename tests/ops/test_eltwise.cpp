// ops/eltwise (add, channel-broadcast multiply, sigmoid, ReLU, channel concat) on the device against the CPU
// references; the references against hand-computed values; splitting under a low binding limit and on a
// tensor larger than lavapipe's 128 MiB maxStorageBufferRange.
#include <gtest/gtest.h>

#include <cmath>

#include "ops/ops_test.hpp"
#include "snvc/error.hpp"
#include "snvc/ops/eltwise.hpp"

using namespace snvc;
using ops::Activation;

namespace {

// Element-wise results are single fp32 operations: the device must match the reference to rounding
// (exp in the sigmoid may differ by a few ulp).
constexpr double kTol = 1e-6;

// Runs every op on fresh data; returns the number of dispatches recorded (7 when nothing is split).
size_t check_all(vk::Context& ctx, const vk::Shape& shape, const std::string& name) {
  const uint32_t seed = test::fresh_seed();
  SCOPED_TRACE(name + " " + vk::shape_str(shape) + ", " + test::seed_note(seed));
  std::mt19937 rng(seed);
  const size_t n = static_cast<size_t>(vk::numel(shape));
  auto a = test::random_vector(rng, n, -3, 3), b = test::random_vector(rng, n, -3, 3);
  vk::Shape gs = shape;
  gs[1] = 1;
  auto g = test::random_vector(rng, static_cast<size_t>(vk::numel(gs)), 0, 1);
  auto ta = test::upload(ctx, shape, a, "a"), tb = test::upload(ctx, shape, b, "b"),
       tg = test::upload(ctx, gs, g, "g");
  auto o_add = test::poisoned(ctx, shape, "add"), o_addr = test::poisoned(ctx, shape, "add_relu");
  auto o_mul = test::poisoned(ctx, shape, "mul"), o_sig = test::poisoned(ctx, shape, "sigmoid");
  auto o_relu = test::poisoned(ctx, shape, "relu");
  vk::Shape cs = shape;
  cs[1] *= 2;
  auto o_cat = test::poisoned(ctx, cs, "cat");
  size_t dispatches = 0;
  {
    vk::Recorder rec(ctx);
    ops::add(ctx, rec, ta, tb, o_add);
    ops::add(ctx, rec, ta, tb, o_addr, Activation::kRelu);
    ops::mul_channel_broadcast(ctx, rec, ta, tg, o_mul);
    ops::sigmoid(ctx, rec, ta, o_sig);
    ops::relu(ctx, rec, ta, o_relu);
    ops::concat_channels(ctx, rec, ta, tb, o_cat);
    rec.submit_and_wait();
    dispatches = rec.dispatches();
  }
  EXPECT_LE(test::rel_err(o_add.download(ctx), ops::add_reference(a, b)), kTol);
  EXPECT_LE(test::rel_err(o_addr.download(ctx), ops::add_reference(a, b, Activation::kRelu)), kTol);
  EXPECT_LE(test::rel_err(o_mul.download(ctx), ops::mul_channel_broadcast_reference(a, shape, g)), kTol);
  EXPECT_LE(test::rel_err(o_sig.download(ctx), ops::sigmoid_reference(a)), kTol);
  EXPECT_LE(test::rel_err(o_relu.download(ctx), ops::relu_reference(a)), kTol);
  EXPECT_EQ(o_cat.download(ctx), ops::concat_channels_reference(a, shape, b, shape));
  test::expect_no_validation_messages(ctx);
  return dispatches;
}

}  // namespace

TEST(EltwiseReference, HandComputed) {
  EXPECT_EQ(ops::add_reference({1, -2, 3}, {4, 1, -5}), (std::vector<float>{5, -1, -2}));
  EXPECT_EQ(ops::add_reference({1, -2, 3}, {4, 1, -5}, Activation::kRelu), (std::vector<float>{5, 0, 0}));
  EXPECT_EQ(ops::relu_reference({-1, 0, 2.5f}), (std::vector<float>{0, 0, 2.5f}));
  // sigmoid(0) = 1/2, sigmoid(ln 3) = 3/4.
  auto s = ops::sigmoid_reference({0, std::log(3.0f)});
  EXPECT_FLOAT_EQ(s[0], 0.5f);
  EXPECT_FLOAT_EQ(s[1], 0.75f);
  // x [N=2, C=2, S=2], g [2, 1, 2]: every channel of sample n scaled by g[n].
  auto m = ops::mul_channel_broadcast_reference({1, 2, 3, 4, 5, 6, 7, 8}, {2, 2, 2}, {10, 100, -1, 0});
  EXPECT_EQ(m, (std::vector<float>{10, 200, 30, 400, -5, 0, -7, 0}));
  // cat([2,1,2], [2,2,2]) along C: per sample, a's channel then b's two.
  auto c = ops::concat_channels_reference({1, 2, 3, 4}, {2, 1, 2}, {5, 6, 7, 8, 9, 10, 11, 12}, {2, 2, 2});
  EXPECT_EQ(c, (std::vector<float>{1, 2, 5, 6, 7, 8, 3, 4, 9, 10, 11, 12}));
}

TEST(Eltwise, Shapes) {
  auto& ctx = test::context();
  check_all(ctx, {1, 1, 1}, "single");
  check_all(ctx, {2, 3, 5, 7}, "odd_2d");
  check_all(ctx, {3, 5, 3, 7, 13}, "odd_3d");
  check_all(ctx, {1, 32, 4, 16, 24}, "trunk_like");
  check_all(ctx, {2, 4, 300, 257}, "several_workgroups");
}

TEST(Eltwise, SplitUnderLowBindLimit) {
  // 64 KiB bindings = 16384 texels: whole-sample boxes, row boxes and element pieces all occur.
  auto& ctx = test::small_bind_context();
  EXPECT_GT(check_all(ctx, {20, 3, 17, 23}, "samples_per_dispatch"), 7u);  // 1173 per sample, 23460 in all
  EXPECT_GT(check_all(ctx, {2, 6, 40, 100}, "rows_per_dispatch"), 7u);  // 24000 per sample, 4000 per channel
  EXPECT_GT(check_all(ctx, {1, 3, 150, 151}, "pieces_per_channel"), 7u);  // 22650 per channel
}

TEST(Eltwise, InPlaceAndIntoChannelOffset) {
  auto& ctx = test::small_bind_context();
  const uint32_t seed = test::fresh_seed();
  SCOPED_TRACE(test::seed_note(seed));
  std::mt19937 rng(seed);
  const vk::Shape s{2, 3, 41, 97};
  auto a = test::random_vector(rng, vk::numel(s)), b = test::random_vector(rng, vk::numel(s));
  auto ta = test::upload(ctx, s, a, "a"), tb = test::upload(ctx, s, b, "b");
  // Channels [3, 6) of a 7-channel tensor; the others keep their poison.
  auto big = test::poisoned(ctx, {2, 7, 41, 97}, "big");
  {
    vk::Recorder rec(ctx);
    ops::add(ctx, rec, ta, tb, ta);  // a += b
    ops::copy_into_channels(ctx, rec, ta, big, 3);
    rec.submit_and_wait();
  }
  const auto want = ops::add_reference(a, b);
  EXPECT_LE(test::rel_err(ta.download(ctx), want), kTol);
  const auto got = big.download(ctx);
  const int64_t S = 41 * 97;
  for (int64_t n = 0; n < 2; ++n)
    for (int64_t c = 0; c < 7; ++c)
      for (int64_t i = 0; i < S; i += 37) {
        const float v = got[(n * 7 + c) * S + i];
        if (c < 3 || c >= 6)
          ASSERT_TRUE(std::isnan(v)) << "channel " << c << " was written";
        else
          ASSERT_EQ(v, want[(n * 3 + c - 3) * S + i]);
      }
  test::expect_no_validation_messages(ctx);
}

TEST(Eltwise, TensorLargerThanMaxStorageBufferRange) {
  // 40M floats = 160 MiB > lavapipe's 128 MiB maxStorageBufferRange; also more elements than one dispatch's
  // 65535 workgroups cover, so the op runs as several dispatches over element ranges.
  auto& ctx = test::context();
  const int64_t n = 40'000'000;
  std::vector<float> x(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i) x[i] = static_cast<float>((i % 1999) - 999) * 0.01f;
  auto tx = test::upload(ctx, {n}, x, "x160MiB");
  auto out = test::poisoned(ctx, {n}, "out160MiB");
  ASSERT_GT(tx.bytes(), 128ull << 20);
  vk::Recorder rec(ctx);
  ops::sigmoid(ctx, rec, tx, out);
  rec.submit_and_wait();
  EXPECT_GE(rec.dispatches(), 3u);
  EXPECT_LE(test::rel_err(out.download(ctx), ops::sigmoid_reference(x)), kTol);
  test::expect_no_validation_messages(ctx);
}

TEST(Eltwise, RejectsBadShapes) {
  auto& ctx = test::context();
  auto a = vk::Tensor::create(ctx, {1, 2, 3, 4}, "a"), b = vk::Tensor::create(ctx, {1, 2, 3, 5}, "b");
  auto g2 = vk::Tensor::create(ctx, {1, 2, 3, 4}, "g2"), o = vk::Tensor::create(ctx, {1, 2, 3, 4}, "o");
  auto small = vk::Tensor::create(ctx, {1, 3, 3, 4}, "small");
  vk::Recorder rec(ctx);
  EXPECT_THROW(ops::add(ctx, rec, a, b, o), Error);
  EXPECT_THROW(ops::mul_channel_broadcast(ctx, rec, a, g2, o), Error);
  EXPECT_THROW(ops::copy_into_channels(ctx, rec, a, small, 2), Error);
  EXPECT_THROW(ops::concat_channels(ctx, rec, a, a, o), Error);
}

TEST(Eltwise, UnalignedSliceViews) {
  // Samples of 15 floats: slices start 60 bytes apart, so their views begin off a 16-byte boundary
  // (skews 1..3).
  for (auto* c : {&test::context(), &test::small_bind_context()}) {
    auto& ctx = *c;
    const uint32_t seed = test::fresh_seed();
    SCOPED_TRACE(test::seed_note(seed));
    std::mt19937 rng(seed);
    auto x = test::random_vector(rng, 4 * 15);
    auto tx = test::upload(ctx, {4, 1, 3, 5}, x, "x");
    auto out = test::poisoned(ctx, {4, 1, 3, 5}, "out");
    vk::Recorder rec(ctx);
    ops::relu(ctx, rec, tx.slice0(1, 2), out.slice0(2, 2));  // samples 1, 2 -> 2, 3
    ops::add(ctx, rec, tx.slice0(3, 1), tx.slice0(0, 1), out.slice0(1, 1));
    rec.submit_and_wait();
    const auto got = out.download(ctx);
    for (int i = 0; i < 15; ++i) {
      EXPECT_TRUE(std::isnan(got[i])) << "sample 0 written at " << i;
      EXPECT_EQ(got[15 + i], x[45 + i] + x[i]);
      EXPECT_EQ(got[30 + i], std::max(x[15 + i], 0.0f));
      EXPECT_EQ(got[45 + i], std::max(x[30 + i], 0.0f));
    }
    test::expect_no_validation_messages(ctx);
  }
}
