// ops/group_norm (2D and 3D, fused ReLU, groups split into parts) on the device against group_norm_reference;
// the reference against hand-computed values.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>

#include "ops/ops_test.hpp"
#include "snvc/error.hpp"
#include "snvc/ops/group_norm.hpp"

using namespace snvc;
using ops::Activation;
using ops::GroupNormParams;

namespace {

// fp32 partial sums of up to 512 values per invocation, combined pairwise, against a two-pass double
// reference.
constexpr double kTol = 1e-5;

size_t run_case(vk::Context& ctx, const vk::Shape& s, int groups, Activation act, const std::string& name,
                float offset = 0.0f) {
  const uint32_t seed = test::fresh_seed();
  SCOPED_TRACE(name + " " + vk::shape_str(s) + " groups " + std::to_string(groups) + ", " +
               test::seed_note(seed));
  std::mt19937 rng(seed);
  GroupNormParams p;
  p.channels = static_cast<int>(s[1]);
  p.groups = groups;
  p.act = act;
  auto gamma = test::random_vector(rng, p.channels, 0.5f, 1.5f), beta = test::random_vector(rng, p.channels);
  auto x = test::random_vector(rng, vk::numel(s), offset - 2, offset + 2);
  ops::GroupNorm gn(ctx, p, gamma, beta, name);
  auto tx = test::upload(ctx, s, x);
  auto out = test::poisoned(ctx, s);
  vk::Recorder rec(ctx);
  gn.record(rec, tx, out);
  rec.submit_and_wait();
  EXPECT_LE(test::rel_err(out.download(ctx), ops::group_norm_reference(p, gamma, beta, x, s)), kTol);
  test::expect_no_validation_messages(ctx);
  return rec.dispatches();
}

}  // namespace

TEST(GroupNormReference, HandComputed) {
  // [1, 2, 2] = channels (-1, 1) and (-1, 1), one group: mean 0, var 1, so y = x / sqrt(1 + eps) * gamma +
  // beta.
  GroupNormParams p;
  p.channels = 2, p.groups = 1, p.eps = 1e-5f;
  const double r = 1 / std::sqrt(1 + 1e-5);
  auto y = ops::group_norm_reference(p, {2, 3}, {1, -1}, {-1, 1, -1, 1}, {1, 2, 2});
  const double want[] = {-2 * r + 1, 2 * r + 1, -3 * r - 1, 3 * r - 1};
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(y[i], want[i], 1e-6) << i;
  // Two groups of one channel: (5, 7) has mean 6, var 1 -> (-r, r); (4, 4) has var 0 -> 0, so y = beta; ReLU.
  p.groups = 2, p.act = Activation::kRelu;
  y = ops::group_norm_reference(p, {1, 1}, {0.5f, -2}, {5, 7, 4, 4}, {1, 2, 2});
  EXPECT_NEAR(y[0], 0.0, 1e-7);  // -r + 0.5 < 0
  EXPECT_NEAR(y[1], r + 0.5, 1e-6);
  EXPECT_EQ(y[2], 0.0f);  // beta -2 through the ReLU
  EXPECT_EQ(y[3], 0.0f);
  // No affine, [2, 1, 4]: per sample (0, 0, 0, 4): mean 1, var 3.
  p.channels = 1, p.groups = 1, p.act = Activation::kNone, p.eps = 1e-5f;
  y = ops::group_norm_reference(p, {}, {}, {0, 0, 0, 4, 1, 1, 1, 1}, {2, 1, 4});
  const double r3 = 1 / std::sqrt(3 + 1e-5);
  EXPECT_NEAR(y[0], -r3, 1e-6);
  EXPECT_NEAR(y[3], 3 * r3, 1e-6);
  EXPECT_NEAR(y[4], 0.0, 1e-7);
}

TEST(GroupNorm, Shapes2D) {
  auto& ctx = test::context();
  run_case(ctx, {2, 32, 9, 13}, 32, Activation::kNone, "one_channel_groups");
  run_case(ctx, {1, 64, 17, 5}, 32, Activation::kRelu, "two_channel_groups_relu");
  run_case(ctx, {3, 12, 7, 11}, 4, Activation::kNone, "three_channel_groups");
  run_case(ctx, {1, 128, 16, 24}, 32, Activation::kRelu, "hourglass2d_like");
}

TEST(GroupNorm, Shapes3D) {
  auto& ctx = test::context();
  run_case(ctx, {2, 32, 4, 9, 11}, 8, Activation::kNone, "odd");
  run_case(ctx, {1, 64, 2, 8, 12}, 32, Activation::kRelu, "hourglass_bottom");
  run_case(ctx, {1, 32, 8, 64, 96}, 32, Activation::kRelu, "two_parts_per_group");   // 49152 per group
  run_case(ctx, {2, 64, 4, 33, 61}, 32, Activation::kNone, "parts_with_remainder");  // 16104 per group
  run_case(ctx, {1, 32, 3, 20, 30}, 16, Activation::kNone, "large_mean", 50.0f);
}

TEST(GroupNorm, SplitUnderLowBindLimit) {
  auto& ctx = test::small_bind_context();  // 16384-texel bindings: parts of 16381 elements
  EXPECT_GT(run_case(ctx, {1, 8, 30, 70}, 2, Activation::kRelu, "several_parts"), 3u);  // 8400 per channel
  EXPECT_GT(run_case(ctx, {20, 16, 7, 9}, 8, Activation::kNone, "group_slabs"),
            3u);  // 126 per group, 160 groups
  EXPECT_GT(run_case(ctx, {1, 2, 3, 90, 100}, 1, Activation::kNone, "pieces"), 3u);  // 27000 per channel
}

TEST(GroupNorm, RejectsBadArguments) {
  auto& ctx = test::context();
  GroupNormParams p;
  p.channels = 30, p.groups = 32;
  EXPECT_THROW(ops::GroupNorm(ctx, p, {}, {}, "gn_bad_groups"), Error);
  p.channels = 64;
  EXPECT_THROW(ops::GroupNorm(ctx, p, std::vector<float>(63), std::vector<float>(63), "gn_short_affine"),
               Error);
  p.act = Activation::kSigmoid;
  EXPECT_THROW(ops::GroupNorm(ctx, p, {}, {}, "gn_sigmoid"), Error);
  p.act = Activation::kNone;
  ops::GroupNorm gn(ctx, p, {}, {}, "gn");
  auto in = vk::Tensor::create(ctx, {1, 32, 4, 4}, "in32"),
       out = vk::Tensor::create(ctx, {1, 32, 4, 4}, "out32");
  vk::Recorder rec(ctx);
  EXPECT_THROW(gn.record(rec, in, out), Error);
}

TEST(GroupNorm, InPlace) {
  auto& ctx = test::small_bind_context();
  const uint32_t seed = test::fresh_seed();
  SCOPED_TRACE(test::seed_note(seed));
  std::mt19937 rng(seed);
  GroupNormParams p;
  p.channels = 6, p.groups = 3, p.act = Activation::kRelu;
  const vk::Shape s{2, 6, 5, 40, 33};
  auto x = test::random_vector(rng, vk::numel(s));
  auto gamma = test::random_vector(rng, 6), beta = test::random_vector(rng, 6);
  ops::GroupNorm gn(ctx, p, gamma, beta, "gn_in_place");
  auto t = test::upload(ctx, s, x);
  vk::Recorder rec(ctx);
  gn.record(rec, t, t);
  rec.submit_and_wait();
  EXPECT_LE(test::rel_err(t.download(ctx), ops::group_norm_reference(p, gamma, beta, x, s)), kTol);
  test::expect_no_validation_messages(ctx);
}

TEST(GroupNorm, TrunkSize) {
  // 32 groups over 32 channels of the paper's grid [1, 32, 32, 128, 192] (96 MiB): 786432 elements per group,
  // 24 parts each, with the device's own binding limits; inputs offset from zero as after a conv.
  auto& ctx = test::context();
  EXPECT_EQ(run_case(ctx, {1, 32, 32, 128, 192}, 32, Activation::kRelu, "trunk", 3.0f), 3u);
}
