// ops/upsample (nearest, 2^k, optional residual + activation) on the device against
// upsample_nearest_reference; the reference against hand-computed values.
#include <gtest/gtest.h>

#include "ops/ops_test.hpp"
#include "snvc/error.hpp"
#include "snvc/ops/upsample.hpp"

using namespace snvc;
using ops::Activation;

namespace {

size_t run_case(vk::Context& ctx, const vk::Shape& s, int f, bool res, Activation act,
                const std::string& name) {
  const uint32_t seed = test::fresh_seed();
  SCOPED_TRACE(name + " " + vk::shape_str(s) + " x" + std::to_string(f) + ", " + test::seed_note(seed));
  std::mt19937 rng(seed);
  const vk::Shape os{s[0], s[1], s[2] * f, s[3] * f};
  auto x = test::random_vector(rng, vk::numel(s));
  auto r = test::random_vector(rng, vk::numel(os));
  auto tx = test::upload(ctx, s, x), tr = test::upload(ctx, os, r, "residual");
  auto out = test::poisoned(ctx, os);
  vk::Recorder rec(ctx);
  ops::upsample_nearest(ctx, rec, tx, out, f, res ? &tr : nullptr, act);
  rec.submit_and_wait();
  // A copy, or one fp32 addition: exact up to the sigmoid's exp.
  EXPECT_LE(
      test::rel_err(out.download(ctx), ops::upsample_nearest_reference(x, s, f, res ? &r : nullptr, act)),
      1e-6);
  test::expect_no_validation_messages(ctx);
  return rec.dispatches();
}

}  // namespace

TEST(UpsampleReference, HandComputed) {
  // [[1, 2], [3, 4]] x2 -> rows 1 1 2 2 / 1 1 2 2 / 3 3 4 4 / 3 3 4 4.
  EXPECT_EQ(ops::upsample_nearest_reference({1, 2, 3, 4}, {1, 1, 2, 2}, 2),
            (std::vector<float>{1, 1, 2, 2, 1, 1, 2, 2, 3, 3, 4, 4, 3, 3, 4, 4}));
  // [[5, -6]] x2 plus a residual of -5 everywhere, then ReLU: 0 0 0 0 / 0 0 0 0 ... (5-5=0, -6-5<0).
  const std::vector<float> r(8, -5.0f);
  EXPECT_EQ(ops::upsample_nearest_reference({5, -6}, {1, 1, 1, 2}, 2, &r, Activation::kRelu),
            std::vector<float>(8, 0.0f));
  EXPECT_EQ(ops::upsample_nearest_reference({7, 8}, {2, 1, 1, 1}, 1), (std::vector<float>{7, 8}));
}

TEST(Upsample, Nearest) {
  auto& ctx = test::context();
  run_case(ctx, {2, 3, 5, 7}, 2, false, Activation::kNone, "x2_odd");
  run_case(ctx, {1, 4, 3, 5}, 4, true, Activation::kRelu, "x4_res_relu");
  run_case(ctx, {1, 2, 4, 3}, 8, true, Activation::kNone, "x8_res");
  run_case(ctx, {1, 32, 16, 16}, 8, true, Activation::kRelu, "hrnet_fuse_like");
  run_case(ctx, {2, 3, 9, 70}, 2, false, Activation::kSigmoid, "wide_sigmoid");
  run_case(ctx, {1, 2, 6, 5}, 1, true, Activation::kNone, "x1");
}

TEST(Upsample, SplitUnderLowBindLimit) {
  auto& ctx = test::small_bind_context();
  EXPECT_GT(run_case(ctx, {7, 6, 9, 11}, 2, true, Activation::kRelu, "plane_slabs"),
            1u);  // 396 per plane, 16632
  // Boxes of 81 output rows and pieces of 16381 columns: box origins that are not multiples of the factor.
  EXPECT_GT(run_case(ctx, {1, 2, 70, 100}, 2, true, Activation::kNone, "row_boxes"), 2u);  // 28000 per plane
  EXPECT_GT(run_case(ctx, {1, 1, 2, 4500}, 4, true, Activation::kNone, "pieces"), 1u);     // rows of 18000
}

TEST(Upsample, RejectsBadArguments) {
  auto& ctx = test::context();
  auto in = vk::Tensor::create(ctx, {1, 2, 3, 4}, "in"), out = vk::Tensor::create(ctx, {1, 2, 9, 12}, "out");
  auto out2 = vk::Tensor::create(ctx, {1, 2, 6, 8}, "out2"), r = vk::Tensor::create(ctx, {1, 2, 6, 9}, "r");
  vk::Recorder rec(ctx);
  EXPECT_THROW(ops::upsample_nearest(ctx, rec, in, out, 3), Error);
  EXPECT_THROW(ops::upsample_nearest(ctx, rec, in, out, 2), Error);
  EXPECT_THROW(ops::upsample_nearest(ctx, rec, in, out2, 2, &r), Error);
}

TEST(Upsample, AccumulateInPlace) {
  // The HRNet fuse pattern: sum = relu(up(x) + sum), with the residual being the output.
  auto& ctx = test::small_bind_context();
  const uint32_t seed = test::fresh_seed();
  SCOPED_TRACE(test::seed_note(seed));
  std::mt19937 rng(seed);
  const vk::Shape s{1, 3, 30, 41}, os{1, 3, 60, 82};
  auto x = test::random_vector(rng, vk::numel(s)), r = test::random_vector(rng, vk::numel(os));
  auto tx = test::upload(ctx, s, x), tr = test::upload(ctx, os, r, "sum");
  vk::Recorder rec(ctx);
  ops::upsample_nearest(ctx, rec, tx, tr, 2, &tr, Activation::kRelu);
  rec.submit_and_wait();
  EXPECT_LE(test::rel_err(tr.download(ctx), ops::upsample_nearest_reference(x, s, 2, &r, Activation::kRelu)),
            1e-6);
  test::expect_no_validation_messages(ctx);
}
