// ops/transpose (last two axes) on the device against transpose_last2_reference; the reference by hand.
#include <gtest/gtest.h>

#include "ops/ops_test.hpp"
#include "snvc/error.hpp"
#include "snvc/ops/transpose.hpp"

using namespace snvc;

namespace {

size_t run_case(vk::Context& ctx, const vk::Shape& s, const std::string& name) {
  const uint32_t seed = test::fresh_seed();
  SCOPED_TRACE(name + " " + vk::shape_str(s) + ", " + test::seed_note(seed));
  std::mt19937 rng(seed);
  auto x = test::random_vector(rng, vk::numel(s));
  auto tx = test::upload(ctx, s, x);
  auto out = test::poisoned(ctx, ops::transpose_last2_shape(s));
  vk::Recorder rec(ctx);
  ops::transpose_last2(ctx, rec, tx, out);
  rec.submit_and_wait();
  EXPECT_EQ(out.download(ctx), ops::transpose_last2_reference(x, s));  // a copy: exact
  test::expect_no_validation_messages(ctx);
  return rec.dispatches();
}

}  // namespace

TEST(TransposeReference, HandComputed) {
  // [[1, 2, 3], [4, 5, 6]] -> [[1, 4], [2, 5], [3, 6]], per plane.
  EXPECT_EQ(ops::transpose_last2_reference({1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12}, {2, 1, 2, 3}),
            (std::vector<float>{1, 4, 2, 5, 3, 6, 7, 10, 8, 11, 9, 12}));
  EXPECT_EQ(ops::transpose_last2_shape({2, 64, 128, 192}), (vk::Shape{2, 64, 192, 128}));
}

TEST(Transpose, Last2) {
  auto& ctx = test::context();
  run_case(ctx, {2, 3, 5, 7}, "odd");
  run_case(ctx, {1, 64, 24, 16}, "bev_like");
  run_case(ctx, {1, 1, 1, 300}, "row");
  run_case(ctx, {3, 300, 1}, "column_rank3");
  run_case(ctx, {2, 2, 270, 9}, "tall");
}

TEST(Transpose, SplitUnderLowBindLimit) {
  auto& ctx = test::small_bind_context();
  EXPECT_GT(run_case(ctx, {9, 5, 21, 19}, "plane_slabs"), 1u);  // 399 per plane, 17955 in all
  EXPECT_GT(run_case(ctx, {1, 2, 130, 150}, "row_boxes"), 1u);  // 19500 per plane
  EXPECT_GT(run_case(ctx, {1, 1, 20000, 2}, "pieces"), 1u);     // one output row reads 2*20000 apart
}

TEST(Transpose, RejectsBadShapes) {
  auto& ctx = test::context();
  auto in = vk::Tensor::create(ctx, {1, 2, 3, 4}, "in"), out = vk::Tensor::create(ctx, {1, 2, 3, 4}, "out");
  vk::Recorder rec(ctx);
  EXPECT_THROW(ops::transpose_last2(ctx, rec, in, out), Error);
}
