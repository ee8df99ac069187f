// ops/pool: average pooling along one axis against avg_pool_axis_reference (and the reference against
// hand-computed values); the BEV view's channel order.
#include <gtest/gtest.h>

#include <cmath>

#include "ops/ops_test.hpp"
#include "snvc/error.hpp"
#include "snvc/ops/pool.hpp"

using namespace snvc;

namespace {

// A mean of n fp32 values, summed in any order, is off the exact mean by at most
// gamma_{n-1} * mean|x| (the sum's rounding, Higham's bound for recursive summation) plus the division's
// (GLSL allows 2.5 ulp, <= 5u relative) and the reference's own rounding to float (u): 6u |mean|. The bound is
// per element: a fixed norm-wise tolerance fails on seeds whose few windows nearly cancel (CI, seed
// 1033882183: two 7 x 7 windows, 1.29e-6 against 1e-6). `abs_mean` is the reference run on |x|.
void expect_within_mean_rounding(const std::vector<float>& got, const std::vector<float>& want,
                                 const std::vector<float>& abs_mean, int64_t n) {
  ASSERT_EQ(got.size(), want.size());
  const double u = std::ldexp(1.0, -24), gamma = (n - 1) * u / (1 - (n - 1) * u);
  for (size_t i = 0; i < got.size(); ++i) {
    // abs_mean is itself rounded to float: 1.01 covers that and the mean's rounding in it.
    const double bound = 1.01 * gamma * abs_mean[i] + 6 * u * std::fabs(want[i]) + 1e-30;
    ASSERT_LE(std::fabs(static_cast<double>(got[i]) - want[i]), bound) << "output " << i;
  }
}

std::vector<float> abs_of(std::vector<float> x) {
  for (auto& v : x) v = std::fabs(v);
  return x;
}

size_t run_case(vk::Context& ctx, const vk::Shape& s, int axis, int k, const std::string& name) {
  const uint32_t seed = test::fresh_seed();
  SCOPED_TRACE(name + " " + vk::shape_str(s) + " axis " + std::to_string(axis) + " k " + std::to_string(k) +
               ", " + test::seed_note(seed));
  std::mt19937 rng(seed);
  auto x = test::random_vector(rng, vk::numel(s));
  auto tx = test::upload(ctx, s, x);
  auto out = test::poisoned(ctx, ops::avg_pool_axis_shape(s, axis, k));
  vk::Recorder rec(ctx);
  ops::avg_pool_axis(ctx, rec, tx, out, axis, k);
  rec.submit_and_wait();
  expect_within_mean_rounding(out.download(ctx), ops::avg_pool_axis_reference(x, s, axis, k),
                              ops::avg_pool_axis_reference(abs_of(x), s, axis, k), k);
  test::expect_no_validation_messages(ctx);
  return rec.dispatches();
}

}  // namespace

TEST(PoolReference, HandComputed) {
  // [1, 1, 4, 2] pooled by 2 along H: rows (1 2), (3 4), (5 6), (7 8) -> (2 3), (6 7).
  EXPECT_EQ(ops::avg_pool_axis_reference({1, 2, 3, 4, 5, 6, 7, 8}, {1, 1, 4, 2}, 2, 2),
            (std::vector<float>{2, 3, 6, 7}));
  // Along the last axis by 3 with a remainder dropped: (1 2 3) (4 5 6) [7] -> 2, 5.
  EXPECT_EQ(ops::avg_pool_axis_reference({1, 2, 3, 4, 5, 6, 7}, {1, 1, 7}, -1, 3),
            (std::vector<float>{2, 5}));
  EXPECT_EQ(ops::avg_pool_axis_shape({1, 32, 32, 128, 192}, 2, 4), (vk::Shape{1, 32, 8, 128, 192}));
}

TEST(Pool, AvgAlongOneAxis) {
  auto& ctx = test::context();
  run_case(ctx, {2, 3, 16, 5, 7}, 2, 4, "trunk_pool_odd");
  run_case(ctx, {1, 32, 32, 16, 24}, 2, 4, "trunk_pool");
  run_case(ctx, {2, 3, 10, 9, 300}, 2, 3, "remainder_dropped");
  run_case(ctx, {3, 7, 5, 13}, -1, 2, "last_axis");
  run_case(ctx, {9, 4, 6}, 0, 4, "first_axis");
}

TEST(Pool, SplitUnderLowBindLimit) {
  auto& ctx = test::small_bind_context();
  EXPECT_GT(run_case(ctx, {6, 4, 16, 7, 9}, 2, 4, "outer_slabs"), 1u);  // 4032 per outer index
  EXPECT_GT(run_case(ctx, {1, 2, 16, 40, 50}, 2, 4, "row_boxes"), 1u);  // 32000 per channel
  EXPECT_GT(run_case(ctx, {1, 1, 4, 100, 100}, 2, 2, "element_pieces"),
            1u);  // 2 rows of 10000 per output row
}

TEST(Pool, BevViewChannelOrder) {
  // [N, C, H, W, L] -> [N, C*H, W, L]: BEV channel c*H + h holds (c, h). Fill element (n, c, h, w, l) with a
  // code naming it, pool nothing, and read the view back through a device op (pool with k = 1) so the view is
  // what the device sees.
  auto& ctx = test::context();
  const int64_t N = 2, C = 3, H = 4, W = 5, L = 6;
  std::vector<float> x(static_cast<size_t>(N * C * H * W * L));
  for (int64_t n = 0, i = 0; n < N; ++n)
    for (int64_t c = 0; c < C; ++c)
      for (int64_t h = 0; h < H; ++h)
        for (int64_t w = 0; w < W; ++w)
          for (int64_t l = 0; l < L; ++l)
            x[i++] = static_cast<float>(n * 10000 + c * 1000 + h * 100 + w * 10 + l);
  auto t = test::upload(ctx, {N, C, H, W, L}, x, "pooled");
  auto bev = ops::bev_view(t);
  EXPECT_EQ(bev.shape(), (vk::Shape{N, C * H, W, L}));
  auto copy = test::poisoned(ctx, bev.shape(), "bev_copy");
  vk::Recorder rec(ctx);
  ops::avg_pool_axis(ctx, rec, bev, copy, 1, 1);
  rec.submit_and_wait();
  const auto got = copy.download(ctx);
  for (int64_t n = 0; n < N; ++n)
    for (int64_t ch = 0; ch < C * H; ++ch)
      for (int64_t w = 0; w < W; ++w)
        for (int64_t l = 0; l < L; ++l) {
          const int64_t c = ch / H, h = ch % H;
          ASSERT_EQ(got[((n * C * H + ch) * W + w) * L + l], n * 10000 + c * 1000 + h * 100 + w * 10 + l)
              << "BEV channel " << ch;
        }
  EXPECT_THROW(ops::bev_view(bev), Error);
  test::expect_no_validation_messages(ctx);
}

TEST(Pool, RejectsBadShapes) {
  auto& ctx = test::context();
  auto in = vk::Tensor::create(ctx, {1, 2, 8, 3}, "in"), out = vk::Tensor::create(ctx, {1, 2, 3, 3}, "out");
  vk::Recorder rec(ctx);
  EXPECT_THROW(ops::avg_pool_axis(ctx, rec, in, out, 2, 4), Error);
  EXPECT_THROW(ops::avg_pool_axis_shape({1, 2, 3}, 3, 1), Error);
  EXPECT_THROW(ops::avg_pool_axis_shape({1, 2, 3}, 2, 4), Error);
}

TEST(Pool, WindowLargerThanOneBindingIsAnError) {
  // One output element reads (k - 1) * inner + 1 = 21001 input elements apart: no binding of 16384 holds
  // that.
  auto& ctx = test::small_bind_context();
  auto in = vk::Tensor::create(ctx, {1, 1, 4, 70, 100}, "in"),
       out = vk::Tensor::create(ctx, {1, 1, 1, 70, 100}, "out");
  vk::Recorder rec(ctx);
  EXPECT_THROW(ops::avg_pool_axis(ctx, rec, in, out, 2, 4), Error);
}

namespace {

size_t run_case_2d(vk::Context& ctx, const vk::Shape& s, int k, const std::string& name) {
  const uint32_t seed = test::fresh_seed();
  SCOPED_TRACE(name + " " + vk::shape_str(s) + " k " + std::to_string(k) + ", " + test::seed_note(seed));
  std::mt19937 rng(seed);
  auto x = test::random_vector(rng, static_cast<size_t>(vk::numel(s)));
  auto tx = test::upload(ctx, s, x);
  auto out = test::poisoned(ctx, ops::avg_pool2d_shape(s, k));
  vk::Recorder rec(ctx);
  ops::avg_pool2d(ctx, rec, tx, out, k);
  rec.submit_and_wait();
  // Window sums of up to 64 x 64 values (rows first, then the row sums): the same per-element bound.
  expect_within_mean_rounding(out.download(ctx), ops::avg_pool2d_reference(x, s, k),
                              ops::avg_pool2d_reference(abs_of(x), s, k), static_cast<int64_t>(k) * k);
  test::expect_no_validation_messages(ctx);
  return rec.dispatches();
}

}  // namespace

TEST(AvgPool2dReference, HandComputed) {
  // [1, 1, 4, 5] = 0..19 row-major, k = 2: windows {0,1,5,6} -> 3, {2,3,7,8} -> 5, {10,11,15,16} -> 13,
  // {12,13,17,18} -> 15; column 4 is dropped.
  std::vector<float> x(20);
  for (int i = 0; i < 20; ++i) x[static_cast<size_t>(i)] = static_cast<float>(i);
  EXPECT_EQ(ops::avg_pool2d_reference(x, {1, 1, 4, 5}, 2), (std::vector<float>{3, 5, 13, 15}));
  // k = 3: one window {0,1,2,5,6,7,10,11,12} -> 6; the last row and two columns are dropped.
  EXPECT_EQ(ops::avg_pool2d_reference(x, {1, 1, 4, 5}, 3), (std::vector<float>{6}));
  // Two planes stay apart: [[1, 2], [3, 4]] and [[10, 20], [30, 40]] with k = 2 -> 2.5, 25.
  EXPECT_EQ(ops::avg_pool2d_reference({1, 2, 3, 4, 10, 20, 30, 40}, {1, 2, 2, 2}, 2),
            (std::vector<float>{2.5f, 25}));
  // The SPP shapes: 96 x 312 pooled by 64 / 32 / 16 / 8 -> 1x4, 3x9, 6x19, 12x39.
  EXPECT_EQ(ops::avg_pool2d_shape({1, 192, 96, 312}, 64), (vk::Shape{1, 192, 1, 4}));
  EXPECT_EQ(ops::avg_pool2d_shape({1, 192, 96, 312}, 32), (vk::Shape{1, 192, 3, 9}));
  EXPECT_EQ(ops::avg_pool2d_shape({1, 192, 96, 312}, 16), (vk::Shape{1, 192, 6, 19}));
  EXPECT_EQ(ops::avg_pool2d_shape({1, 192, 96, 312}, 8), (vk::Shape{1, 192, 12, 39}));
}

TEST(AvgPool2d, SppKernels) {
  auto& ctx = test::context();
  for (int k : {64, 32, 16, 8}) run_case_2d(ctx, {1, 24, 96, 312}, k, "spp_k" + std::to_string(k));
  for (int k : {32, 16, 8, 4, 2}) run_case_2d(ctx, {2, 3, 32, 104}, k, "quarter_k" + std::to_string(k));
}

TEST(AvgPool2d, OddShapes) {
  auto& ctx = test::context();
  run_case_2d(ctx, {1, 3, 37, 53}, 5, "odd_k5");
  run_case_2d(ctx, {2, 5, 9, 300}, 3, "wide_k3");
  run_case_2d(ctx, {1, 2, 7, 7}, 7, "k_equals_map");
  run_case_2d(ctx, {3, 1, 65, 200}, 64, "k64_one_row");
  run_case_2d(ctx, {1, 70, 11, 13}, 1, "k1_copy");
}

TEST(AvgPool2d, SplitUnderLowBindLimit) {
  auto& ctx = test::small_bind_context();                                // 16381 elements per binding
  EXPECT_GT(run_case_2d(ctx, {8, 4, 20, 30}, 2, "plane_slabs"), 1u);     // 600 per plane, 19200
  EXPECT_GT(run_case_2d(ctx, {1, 2, 96, 312}, 2, "row_boxes"), 2u);      // 29952 per plane
  EXPECT_GT(run_case_2d(ctx, {1, 2, 96, 312}, 32, "spp_k32_rows"), 5u);  // a window row pair does not fit
  EXPECT_GT(run_case_2d(ctx, {1, 1, 2, 12000}, 2, "row_pieces"), 2u);    // one output row reads 24000
}

TEST(AvgPool2d, RejectsBadArguments) {
  auto& ctx = test::context();
  EXPECT_THROW(ops::avg_pool2d_shape({1, 2, 4, 100}, 5), Error);  // k > H
  EXPECT_THROW(ops::avg_pool2d_shape({1, 2, 100, 4}, 5), Error);  // k > W
  EXPECT_THROW(ops::avg_pool2d_shape({1, 2, 8, 8}, 0), Error);
  EXPECT_THROW(ops::avg_pool2d_shape({1, 2, 8, 8, 8}, 2), Error);
  EXPECT_THROW(ops::avg_pool2d_reference(std::vector<float>(10), {1, 1, 2, 5}, 3), Error);
  auto in = vk::Tensor::create(ctx, {1, 2, 8, 9}, "in"), out = vk::Tensor::create(ctx, {1, 2, 4, 5}, "out");
  vk::Recorder rec(ctx);
  EXPECT_THROW(ops::avg_pool2d(ctx, rec, in, out, 2), Error);   // expects [1, 2, 4, 4]
  EXPECT_THROW(ops::avg_pool2d(ctx, rec, in, out, 16), Error);  // k > H
  try {
    ops::avg_pool2d(ctx, rec, in, out, 9);
    ADD_FAILURE() << "k = 9 on an 8 x 9 map was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("k <= H"), std::string::npos) << e.what();
  }
  EXPECT_EQ(rec.dispatches(), 0u);
}

TEST(AvgPool2d, WindowLargerThanOneBindingIsAnError) {
  // k = 64 on a 312-wide map: one window spans 63 * 312 + 64 = 19720 elements > 16381.
  auto& ctx = test::small_bind_context();
  auto in = vk::Tensor::create(ctx, {1, 1, 96, 312}, "in"),
       out = vk::Tensor::create(ctx, {1, 1, 1, 4}, "out");
  vk::Recorder rec(ctx);
  EXPECT_THROW(ops::avg_pool2d(ctx, rec, in, out, 64), Error);
}
