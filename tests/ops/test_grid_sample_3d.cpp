// ops/grid_sample_3d on the device against grid_sample_3d_reference; the reference against hand-computed
// values; both against PyTorch's own 5-D grid_sample (fixture from tools/fixtures/grid_sample_3d_fixture.py).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "ops/ops_test.hpp"
#include "snvc/error.hpp"
#include "snvc/ops/grid_sample_3d.hpp"

using namespace snvc;

namespace {

// Trilinear weights and 8 products per output in fp32 against double: rounding only.
constexpr double kTol = 1e-5;

// A grid of P points per sample in [-1.2, 1.2]^3; every 5th point is moved onto a plane (integer iz, -1..D)
// so that points lie exactly on slab boundaries too.
std::vector<float> make_grid(std::mt19937& rng, int64_t N, int64_t P, int64_t D, bool align) {
  auto g = test::random_vector(rng, static_cast<size_t>(N * P * 3), -1.2f, 1.2f);
  std::uniform_int_distribution<int64_t> plane(-1, D);
  for (int64_t i = 0; i < N * P; i += 5) {
    const double k = static_cast<double>(plane(rng));
    g[static_cast<size_t>(i * 3 + 2)] =
        static_cast<float>(align ? (D > 1 ? 2 * k / static_cast<double>(D - 1) - 1 : 0.0)
                                 : (2 * k + 1) / static_cast<double>(D) - 1);
  }
  return g;
}

// Samples vol into channels [c0, c0 + C) of a poisoned [N, Ct, trailing...] output; the other channels must
// stay NaN. Returns the number of dispatches.
size_t run_case(vk::Context& ctx, const vk::Shape& vs, const vk::Shape& trailing, int64_t Ct, int64_t c0,
                bool align, const std::string& name) {
  const uint32_t seed = test::fresh_seed();
  SCOPED_TRACE(name + " " + vk::shape_str(vs) + (align ? " align_corners" : "") + ", " +
               test::seed_note(seed));
  std::mt19937 rng(seed);
  const int64_t N = vs[0], C = vs[1], D = vs[2];
  const int64_t P = vk::numel(trailing);
  auto v = test::random_vector(rng, vk::numel(vs));
  auto g = make_grid(rng, N, P, D, align);
  vk::Shape os{N, Ct};
  os.insert(os.end(), trailing.begin(), trailing.end());
  auto tv = test::upload(ctx, vs, v, "vol"), tg = test::upload(ctx, {N, P, 3}, g, "grid");
  auto out = test::poisoned(ctx, os, "out");
  vk::Recorder rec(ctx);
  ops::grid_sample_3d(ctx, rec, tv, tg, out, align, c0);
  rec.submit_and_wait();
  const auto got = out.download(ctx);
  const auto want = ops::grid_sample_3d_reference(v, vs, g, align);
  std::vector<float> mine;
  int64_t touched = 0;  // elements outside [c0, c0 + C) that are no longer NaN
  for (int64_t n = 0; n < N; ++n)
    for (int64_t c = 0; c < Ct; ++c) {
      const auto first = got.begin() + (n * Ct + c) * P;
      if (c >= c0 && c < c0 + C) {
        mine.insert(mine.end(), first, first + P);
        continue;
      }
      for (int64_t p = 0; p < P; ++p) touched += std::isnan(first[p]) ? 0 : 1;
    }
  EXPECT_EQ(touched, 0) << "elements of channels outside [c0, c0 + C) were written";
  EXPECT_LE(test::rel_err(mine, want), kTol);
  test::expect_no_validation_messages(ctx);
  return rec.dispatches();
}

}  // namespace

TEST(GridSample3dReference, HandComputed) {
  // vol [1, 1, 2, 2, 2] with v(z, y, x) = 4z + 2y + x (trilinear interpolation of it is exact inside).
  const std::vector<float> v{0, 1, 2, 3, 4, 5, 6, 7};
  const vk::Shape vs{1, 1, 2, 2, 2};
  // align_corners=true: i = (g + 1) / 2 for every axis (size 2).
  //  (0, 0, 0) -> (0.5, 0.5, 0.5) = 3.5;  (1, -1, -1) -> x = 1 = 1;  (-1, 1, 1) -> 6;  (0.5, 0, -1) -> 0.75 +
  //  1 = 1.75 (2, 0, 0) -> ix = 1.5: column 2 outside, half of x = 1 at (0.5, 0.5): (1 + 3 + 5 + 7) / 4 / 2 =
  //  2
  auto y = ops::grid_sample_3d_reference(v, vs, {0, 0, 0, 1, -1, -1, -1, 1, 1, 0.5f, 0, -1, 2, 0, 0}, true);
  const std::vector<float> want_true{3.5f, 1, 6, 1.75f, 2};
  ASSERT_EQ(y.size(), want_true.size());
  for (size_t i = 0; i < y.size(); ++i) EXPECT_NEAR(y[i], want_true[i], 1e-6) << "point " << i;
  // align_corners=false: i = g + 0.5.
  //  (0, 0, 0) -> 0.5 each = 3.5;  (1, 1, 1) -> 1.5 each: only voxel (1, 1, 1), weight 1/8 -> 0.875
  //  (-1, -1, -1) -> -0.5 each: only voxel 0 (value 0) -> 0;  (-2, 0, 0) -> ix = -1.5: outside -> 0
  //  (0.5, -0.5, -0.5) -> (1, 0, 0) = 1
  y = ops::grid_sample_3d_reference(v, vs, {0, 0, 0, 1, 1, 1, -1, -1, -1, -2, 0, 0, 0.5f, -0.5f, -0.5f},
                                    false);
  const std::vector<float> want_false{3.5f, 0.875f, 0, 0, 1};
  ASSERT_EQ(y.size(), want_false.size());
  for (size_t i = 0; i < y.size(); ++i) EXPECT_NEAR(y[i], want_false[i], 1e-6) << "point " << i;
}

TEST(GridSample3d, MatchesPyTorch) {
  auto t = test::read_fixture_values(test::source_dir() + "/tests/ops/fixtures/grid_sample_3d.txt");
  const vk::Shape vs{2, 3, 4, 5, 6};
  ASSERT_EQ(t["vol"].size(), 720u);
  ASSERT_EQ(t["grid"].size(), 144u);
  auto& ctx = test::context();
  for (bool align : {false, true}) {
    SCOPED_TRACE(align ? "align_corners=True" : "align_corners=False");
    const auto& want = t[align ? "out_align_true" : "out_align_false"];
    ASSERT_EQ(want.size(), 144u);
    EXPECT_LE(test::rel_err(ops::grid_sample_3d_reference(t["vol"], vs, t["grid"], align), want), 1e-6);
    auto vol = test::upload(ctx, vs, t["vol"], "vol"),
         grid = test::upload(ctx, {2, 24, 3}, t["grid"], "grid");
    auto out = test::poisoned(ctx, {2, 3, 2, 3, 4}, "out");
    vk::Recorder rec(ctx);
    ops::grid_sample_3d(ctx, rec, vol, grid, out, align);
    rec.submit_and_wait();
    const auto got = out.download(ctx);
    EXPECT_LE(test::rel_err(got, want), 1e-6);
    for (size_t i = 0; i < got.size(); ++i) EXPECT_NEAR(got[i], want[i], 1e-6) << "element " << i;
  }
  test::expect_no_validation_messages(ctx);
}

TEST(GridSample3d, MatchesReference) {
  auto& ctx = test::context();
  for (bool align : {false, true}) {
    EXPECT_EQ(run_case(ctx, {2, 3, 5, 7, 9}, {3, 5, 7}, 3, 0, align, "odd"), 1u);
    run_case(ctx, {1, 5, 4, 6, 11}, {67}, 9, 3, align, "c0_and_channels_not_multiple_of_4");
    run_case(ctx, {2, 2, 3, 3, 3}, {2, 2, 2, 3}, 7, 5, align, "c0_last_channels_rank6_out");
    run_case(ctx, {1, 16, 12, 24, 78}, {24, 5, 38}, 16, 0, align, "model_like");
    run_case(ctx, {3, 1, 1, 1, 9}, {2, 33}, 2, 1, align, "one_plane_one_row");
  }
}

TEST(GridSample3d, SplitUnderLowBindLimit) {
  auto& ctx = test::small_bind_context();  // 16384-texel bindings
  // 240 volume floats per sample (24000 in all): slabs of samples.
  EXPECT_GT(run_case(ctx, {100, 4, 3, 4, 5}, {3, 4}, 6, 1, false, "samples_per_dispatch"), 1u);
  // D*H*W = 8000 per channel: 2 channels per dispatch.
  EXPECT_GE(run_case(ctx, {1, 7, 10, 20, 40}, {1500}, 9, 2, true, "channels_per_dispatch"), 4u);
  // 7000 points (21000 grid floats): pieces of points.
  EXPECT_GE(run_case(ctx, {2, 3, 4, 10, 10}, {7, 1000}, 3, 0, false, "points_per_dispatch"), 4u);
  // D*H*W = 40000 > 16381: slabs of 20 planes overlapping by one ([0, 20), [19, 39), [38, 50)).
  for (bool align : {false, true})
    EXPECT_GE(run_case(ctx, {2, 3, 50, 20, 40}, {2000}, 5, 1, align, "volume_slabs_along_d"), 18u);
}

TEST(GridSample3d, RejectsBadShapes) {
  auto& ctx = test::context();
  auto vol = vk::Tensor::create(ctx, {1, 4, 3, 8, 8}, "vol"),
       grid = vk::Tensor::create(ctx, {1, 60, 3}, "grid");
  auto out = vk::Tensor::create(ctx, {1, 8, 3, 4, 5}, "out"),
       bad = vk::Tensor::create(ctx, {1, 8, 3, 4, 6}, "bad");
  auto grid2 = vk::Tensor::create(ctx, {1, 60, 2}, "grid2"),
       vol4 = vk::Tensor::create(ctx, {1, 4, 8, 8}, "vol4");
  vk::Recorder rec(ctx);
  EXPECT_THROW(ops::grid_sample_3d(ctx, rec, vol, grid, bad, false), Error);
  EXPECT_THROW(ops::grid_sample_3d(ctx, rec, vol, grid2, out, false), Error);
  EXPECT_THROW(ops::grid_sample_3d(ctx, rec, vol4, grid, out, false), Error);
  EXPECT_THROW(ops::grid_sample_3d(ctx, rec, vol, grid, out, false, 5), Error);  // channels [5, 9) of 8
  EXPECT_NO_THROW(ops::grid_sample_3d(ctx, rec, vol, grid, out, false, 4));
}

TEST(GridSample3d, RejectsPlanesOverBindLimit) {
  // Two 100 x 100 planes (20000 floats) do not fit a 16384-texel binding: the error names the volume.
  auto& ctx = test::small_bind_context();
  auto vol = vk::Tensor::create(ctx, {1, 1, 3, 100, 100}, "big_vol"),
       grid = vk::Tensor::create(ctx, {1, 4, 3}, "g");
  auto out = vk::Tensor::create(ctx, {1, 1, 4}, "o");
  vk::Recorder rec(ctx);
  try {
    ops::grid_sample_3d(ctx, rec, vol, grid, out, true);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("big_vol"), std::string::npos) << e.what();
  }
}
