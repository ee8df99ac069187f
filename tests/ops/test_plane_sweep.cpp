// ops/plane_sweep on the device against plane_sweep_reference; the reference against hand-computed values.
#include <gtest/gtest.h>

#include <cmath>

#include "ops/ops_test.hpp"
#include "snvc/error.hpp"
#include "snvc/ops/plane_sweep.hpp"

using namespace snvc;

namespace {

// The left half is a copy; the right half is one fp32 lerp whose weights are exact (see the shader): rounding
// only.
constexpr double kTol = 1e-6;

enum class Shifts { kRandom, kIntegers, kFractional, kBeyondWidth, kZero, kMixed };

std::vector<float> make_shifts(std::mt19937& rng, Shifts kind, int64_t N, int64_t D, int64_t W) {
  std::vector<float> s(static_cast<size_t>(N * D));
  std::uniform_real_distribution<float> u(-2.0f, static_cast<float>(W) + 2.0f);
  std::uniform_int_distribution<int> ui(-2, static_cast<int>(W) + 1);
  for (size_t i = 0; i < s.size(); ++i) {
    switch (kind) {
      case Shifts::kRandom:
        s[i] = u(rng);
        break;
      case Shifts::kIntegers:
        s[i] = static_cast<float>(ui(rng));
        break;
      case Shifts::kFractional:
        s[i] = static_cast<float>(ui(rng)) + 0.25f + 0.5f * static_cast<float>(i % 2);
        break;
      case Shifts::kBeyondWidth:
        s[i] = static_cast<float>(W) + 0.5f + static_cast<float>(i) * 3.0f;
        break;
      case Shifts::kZero:
        s[i] = 0.0f;
        break;
      case Shifts::kMixed: {
        const float pick[] = {
            0.0f, 1.0f,  2.4f, 0.999f, -0.5f, static_cast<float>(W - 1), static_cast<float>(W),
            1e6f, -1e6f, 40.0f};
        s[i] = pick[i % 10];
        break;
      }
    }
  }
  return s;
}

// Runs the op on a poisoned output; returns the number of dispatches.
size_t run_case(vk::Context& ctx, const vk::Shape& fs, int64_t D, Shifts kind, const std::string& name) {
  const uint32_t seed = test::fresh_seed();
  SCOPED_TRACE(name + " " + vk::shape_str(fs) + " D=" + std::to_string(D) + ", " + test::seed_note(seed));
  std::mt19937 rng(seed);
  const int64_t N = fs[0], C = fs[1], H = fs[2], W = fs[3];
  auto l = test::random_vector(rng, vk::numel(fs)), r = test::random_vector(rng, vk::numel(fs));
  auto s = make_shifts(rng, kind, N, D, W);
  auto tl = test::upload(ctx, fs, l, "left"), tr = test::upload(ctx, fs, r, "right");
  auto ts = test::upload(ctx, {N, D}, s, "shifts");
  auto out = test::poisoned(ctx, {N, 2 * C, D, H, W}, "psv");
  vk::Recorder rec(ctx);
  ops::plane_sweep(ctx, rec, tl, tr, ts, out);
  rec.submit_and_wait();
  const auto got = out.download(ctx);
  const auto want = ops::plane_sweep_reference(l, r, fs, s, D);
  EXPECT_LE(test::rel_err(got, want), kTol);
  if (kind == Shifts::kBeyondWidth) {
    // Every shift exceeds W - 1: the right half is exactly zero.
    int64_t nonzero = 0;
    for (int64_t n = 0; n < N; ++n)
      for (int64_t i = (n * 2 * C + C) * D * H * W; i < (n + 1) * 2 * C * D * H * W; ++i)
        nonzero += got[static_cast<size_t>(i)] == 0.0f ? 0 : 1;
    EXPECT_EQ(nonzero, 0) << "right-half elements are not 0";
  }
  if (kind == Shifts::kZero) {
    EXPECT_EQ(got, want);  // shift 0: both halves are exact copies
  }
  test::expect_no_validation_messages(ctx);
  return rec.dispatches();
}

}  // namespace

TEST(PlaneSweepReference, HandComputed) {
  // left = [[1, 2, 3, 4]], right = [[10, 20, 30, 40]] (N = C = H = 1, W = 4); planes with shifts 0, 1, 0.5,
  // 5, -1.
  const std::vector<float> l{1, 2, 3, 4}, r{10, 20, 30, 40};
  const auto y = ops::plane_sweep_reference(l, r, {1, 1, 1, 4}, {0, 1, 0.5f, 5, -1}, 5);
  ASSERT_EQ(y.size(), 2u * 5 * 4);
  for (int k = 0; k < 5; ++k)
    for (int w = 0; w < 4; ++w) EXPECT_EQ(y[static_cast<size_t>(k * 4 + w)], l[static_cast<size_t>(w)]);
  const std::vector<float> want{
      10, 20, 30, 40,  // shift 0: x = w
      0,  10, 20, 30,  // shift 1: x = w - 1, w = 0 is outside
      0,  15, 25, 35,  // shift 0.5: x = -0.5 outside, then midpoints
      0,  0,  0,  0,   // shift 5 > W - 1: everything outside
      20, 30, 40, 0,   // shift -1: x = w + 1, w = 3 -> x = 4 > W - 1
  };
  for (size_t i = 0; i < want.size(); ++i) EXPECT_FLOAT_EQ(y[20 + i], want[i]) << "right element " << i;
  // x = W - 1 exactly takes right[W - 1] (x1 = min(x0 + 1, W - 1)); x just above 0 blends the first two.
  const auto z = ops::plane_sweep_reference(l, r, {1, 1, 1, 4}, {0.25f}, 1);
  EXPECT_FLOAT_EQ(z[4 + 0], 0);      // x = -0.25
  EXPECT_FLOAT_EQ(z[4 + 1], 17.5f);  // x = 0.75
  EXPECT_FLOAT_EQ(z[4 + 3], 37.5f);  // x = 2.75
}

TEST(PlaneSweep, MatchesReference) {
  auto& ctx = test::context();
  EXPECT_EQ(run_case(ctx, {2, 3, 5, 7}, 4, Shifts::kRandom, "odd_random"), 2u);  // one dispatch per half
  run_case(ctx, {1, 5, 3, 13}, 6, Shifts::kIntegers, "integers");
  run_case(ctx, {2, 2, 4, 9}, 5, Shifts::kFractional, "fractional");
  run_case(ctx, {1, 3, 2, 11}, 4, Shifts::kBeyondWidth, "beyond_width");
  run_case(ctx, {3, 2, 3, 5}, 3, Shifts::kZero, "zero");
  run_case(ctx, {1, 4, 3, 41}, 10, Shifts::kMixed, "mixed_edges");
  run_case(ctx, {1, 8, 12, 39}, 12, Shifts::kRandom, "model_like");  // DSGN R-tiny-like sizes
  run_case(ctx, {1, 1, 1, 1}, 2, Shifts::kRandom, "one_pixel");
}

TEST(PlaneSweep, SplitUnderLowBindLimit) {
  auto& ctx = test::small_bind_context();  // 16384-texel bindings
  // One sample's half is 4 * 7 * 600 = 16800 > 16384: channel slabs.
  EXPECT_GT(run_case(ctx, {2, 4, 20, 30}, 7, Shifts::kRandom, "channel_slabs"), 2u);
  // One channel of the output (D * HW = 20 * 1000) exceeds the limit: plane rows.
  EXPECT_GT(run_case(ctx, {1, 3, 25, 40}, 20, Shifts::kFractional, "plane_rows"), 6u);
  // Many small samples per dispatch, sample slabs (out 2 * 2 * 3 * 35 = 420 per sample).
  EXPECT_GT(run_case(ctx, {50, 2, 5, 7}, 3, Shifts::kMixed, "sample_slabs"), 2u);
  // Planes of H * W = 5050 (not a multiple of 4): the bindings start off a 16-byte boundary (skewed spans).
  EXPECT_GT(run_case(ctx, {1, 2, 50, 101}, 3, Shifts::kRandom, "skewed"), 2u);
}

TEST(PlaneSweep, RejectsBadShapes) {
  auto& ctx = test::context();
  auto l = vk::Tensor::create(ctx, {1, 4, 3, 5}, "left"), r = vk::Tensor::create(ctx, {1, 4, 3, 5}, "right");
  auto r2 = vk::Tensor::create(ctx, {1, 4, 3, 6}, "right2");
  auto s = vk::Tensor::create(ctx, {1, 6}, "shifts"), s2 = vk::Tensor::create(ctx, {2, 6}, "shifts2");
  auto out = vk::Tensor::create(ctx, {1, 8, 6, 3, 5}, "out"),
       bad = vk::Tensor::create(ctx, {1, 8, 5, 3, 5}, "bad");
  vk::Recorder rec(ctx);
  EXPECT_THROW(ops::plane_sweep(ctx, rec, l, r2, s, out), Error);
  EXPECT_THROW(ops::plane_sweep(ctx, rec, l, r, s2, out), Error);
  EXPECT_THROW(ops::plane_sweep(ctx, rec, l, r, s, bad), Error);
  EXPECT_NO_THROW(ops::plane_sweep(ctx, rec, l, r, s, out));
}
