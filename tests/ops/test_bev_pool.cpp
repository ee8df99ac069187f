// ops/bev_pool (height pooling into BEV channels c * Y' + y') on the device against bev_pool_reference; the
// reference against hand-computed values.
#include <gtest/gtest.h>

#include "ops/ops_test.hpp"
#include "snvc/error.hpp"
#include "snvc/ops/bev_pool.hpp"

using namespace snvc;

namespace {

size_t run_case(vk::Context& ctx, const vk::Shape& s, int k, const std::string& name) {
  const uint32_t seed = test::fresh_seed();
  SCOPED_TRACE(name + " " + vk::shape_str(s) + " k " + std::to_string(k) + ", " + test::seed_note(seed));
  std::mt19937 rng(seed);
  auto x = test::random_vector(rng, vk::numel(s));
  auto tx = test::upload(ctx, s, x);
  auto out = test::poisoned(ctx, ops::bev_pool_shape(s, k));
  vk::Recorder rec(ctx);
  ops::bev_pool(ctx, rec, tx, out, k);
  rec.submit_and_wait();
  // k fp32 additions and one multiply in a different order than the double reference.
  EXPECT_LE(test::rel_err(out.download(ctx), ops::bev_pool_reference(x, s, k)), 1e-6);
  test::expect_no_validation_messages(ctx);
  return rec.dispatches();
}

}  // namespace

TEST(BevPoolReference, HandComputed) {
  // One channel, Z = 2, Y = 4, X = 1, k = 2: heights (1, 3 | 5, 7) at z 0 and (2, 4 | 6, 8) at z 1.
  // out channel y' = 0: (2, 3); y' = 1: (6, 7) -> [[2], [3]], [[6], [7]].
  const std::vector<float> in{1, 3, 5, 7, 2, 4, 6, 8};
  EXPECT_EQ(ops::bev_pool_reference(in, {1, 1, 2, 4, 1}, 2), (std::vector<float>{2, 3, 6, 7}));
  // Two channels, Y = k: channel c of the output is the mean over height of channel c.
  EXPECT_EQ(ops::bev_pool_reference({1, 3, 10, 20}, {1, 2, 1, 2, 1}, 2), (std::vector<float>{2, 15}));
  EXPECT_THROW(ops::bev_pool_shape({1, 2, 3, 5, 4}, 4), Error);
}

TEST(BevPool, MatchesReference) {
  auto& ctx = test::context();
  run_case(ctx, {1, 3, 5, 8, 7}, 4, "tiny_like");
  run_case(ctx, {2, 5, 9, 20, 70}, 4, "dsgn_height");
  run_case(ctx, {1, 2, 3, 6, 9}, 3, "k3");
  run_case(ctx, {1, 1, 2, 4, 3}, 1, "k1");
}

TEST(BevPool, SplitUnderLowBindLimit) {
  auto& ctx = test::small_bind_context();
  EXPECT_GT(run_case(ctx, {2, 6, 10, 8, 400}, 4, "q_slabs"), 1u);
  EXPECT_GT(run_case(ctx, {1, 1, 3, 8, 1000}, 4, "rows"), 1u);
}
