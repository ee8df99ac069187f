// ops/grid_sample on the device against grid_sample_reference; the reference against hand-computed values;
// both against PyTorch's own grid_sample (fixture from tools/fixtures/grid_sample_fixture.py).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "ops/ops_test.hpp"
#include "snvc/error.hpp"
#include "snvc/ops/grid_sample.hpp"

using namespace snvc;

namespace {

// Bilinear weights and 4 products per output in fp32 against double: rounding only.
constexpr double kTol = 1e-5;

struct Views {
  vk::Shape feat_shape;
  int64_t P;
};

// Samples a left and a right feature map into channels [0, C) and [C, 2C) of one poisoned voxel tensor.
void run_case(vk::Context& ctx, const vk::Shape& fs, const vk::Shape& voxel, bool align,
              const std::string& name, size_t min_dispatches = 2) {
  const uint32_t seed = test::fresh_seed();
  SCOPED_TRACE(name + (align ? " align_corners" : "") + ", " + test::seed_note(seed));
  std::mt19937 rng(seed);
  const int64_t N = fs[0], C = fs[1];
  int64_t P = 1;
  for (size_t i = 0; i < voxel.size(); ++i) P *= voxel[i];
  auto fl = test::random_vector(rng, vk::numel(fs)), fr = test::random_vector(rng, vk::numel(fs));
  auto gl = test::random_vector(rng, N * P * 2, -1.2f, 1.2f),
       gr = test::random_vector(rng, N * P * 2, -1.2f, 1.2f);
  vk::Shape os{N, 2 * C};
  os.insert(os.end(), voxel.begin(), voxel.end());
  auto tfl = test::upload(ctx, fs, fl, "feat_left"), tfr = test::upload(ctx, fs, fr, "feat_right");
  auto tgl = test::upload(ctx, {N, P, 2}, gl, "grid_left"),
       tgr = test::upload(ctx, {N, P, 2}, gr, "grid_right");
  auto out = test::poisoned(ctx, os, "voxel");
  size_t dispatches = 0;
  {
    vk::Recorder rec(ctx);
    ops::grid_sample(ctx, rec, tfl, tgl, out, align, 0);
    ops::grid_sample(ctx, rec, tfr, tgr, out, align, C);
    rec.submit_and_wait();
    dispatches = rec.dispatches();
  }
  EXPECT_GE(dispatches, min_dispatches);
  const auto wl = ops::grid_sample_reference(fl, fs, gl, align),
             wr = ops::grid_sample_reference(fr, fs, gr, align);
  std::vector<float> want;
  for (int64_t n = 0; n < N; ++n) {
    want.insert(want.end(), wl.begin() + n * C * P, wl.begin() + (n + 1) * C * P);
    want.insert(want.end(), wr.begin() + n * C * P, wr.begin() + (n + 1) * C * P);
  }
  EXPECT_LE(test::rel_err(out.download(ctx), want), kTol);
  test::expect_no_validation_messages(ctx);
}

}  // namespace

TEST(GridSampleReference, HandComputed) {
  // feat [1, 1, 2, 3] = [[1, 2, 3], [4, 5, 6]] (H = 2, W = 3).
  const std::vector<float> f{1, 2, 3, 4, 5, 6};
  const vk::Shape fs{1, 1, 2, 3};
  // align_corners=false: ix = ((gx + 1) * 3 - 1) / 2, iy = ((gy + 1) * 2 - 1) / 2.
  //  (0, -0.5)   -> (ix, iy) = (1, 0): the centre of pixel (0, 1) = 2
  //  (0, 0)      -> (1, 0.5): between rows, (2 + 5) / 2 = 3.5
  //  (1/3, 0)    -> (1.5, 0.5): mean of 2, 3, 5, 6 = 4
  //  (-1, -1)    -> (-0.5, -0.5): only pixel (0, 0) inside, weight 1/4 -> 0.25
  //  (-2, 0)     -> ix = -2: both columns outside -> 0
  //  (1, 1)      -> (2.5, 1.5): only pixel (1, 2) inside, weight 1/4 -> 1.5
  auto y = ops::grid_sample_reference(f, fs, {0, -0.5f, 0, 0, 1.0f / 3, 0, -1, -1, -2, 0, 1, 1}, false);
  const std::vector<float> want_false{2, 3.5f, 4, 0.25f, 0, 1.5f};
  ASSERT_EQ(y.size(), want_false.size());
  for (size_t i = 0; i < y.size(); ++i) EXPECT_NEAR(y[i], want_false[i], 1e-6) << "point " << i;
  // align_corners=true: ix = (gx + 1), iy = (gy + 1) / 2.
  //  (-1, -1) -> (0, 0) = 1;  (1, 1) -> (2, 1) = 6;  (0, 0) -> (1, 0.5) = 3.5;  (0.5, -1) -> (1.5, 0) = 2.5
  //  (1.5, -1) -> (2.5, 0): column 3 outside, half of pixel (0, 2) -> 1.5;  (3, 0) -> ix = 4: outside -> 0
  y = ops::grid_sample_reference(f, fs, {-1, -1, 1, 1, 0, 0, 0.5f, -1, 1.5f, -1, 3, 0}, true);
  const std::vector<float> want_true{1, 6, 3.5f, 2.5f, 1.5f, 0};
  ASSERT_EQ(y.size(), want_true.size());
  for (size_t i = 0; i < y.size(); ++i) EXPECT_NEAR(y[i], want_true[i], 1e-6) << "point " << i;
}

TEST(GridSample, MatchesPyTorch) {
  auto t = test::read_fixture_values(test::source_dir() + "/tests/ops/fixtures/grid_sample.txt");
  const vk::Shape fs{2, 3, 5, 7};
  ASSERT_EQ(t["feat"].size(), 210u);
  ASSERT_EQ(t["grid"].size(), 96u);
  auto& ctx = test::context();
  for (bool align : {false, true}) {
    SCOPED_TRACE(align ? "align_corners=True" : "align_corners=False");
    const auto& want = t[align ? "out_align_true" : "out_align_false"];
    ASSERT_EQ(want.size(), 144u);
    EXPECT_LE(test::rel_err(ops::grid_sample_reference(t["feat"], fs, t["grid"], align), want), 1e-6);
    auto feat = test::upload(ctx, fs, t["feat"], "feat"),
         grid = test::upload(ctx, {2, 24, 2}, t["grid"], "grid");
    auto out = test::poisoned(ctx, {2, 3, 2, 3, 4}, "voxel");
    vk::Recorder rec(ctx);
    ops::grid_sample(ctx, rec, feat, grid, out, align);
    rec.submit_and_wait();
    const auto got = out.download(ctx);
    EXPECT_LE(test::rel_err(got, want), 1e-6);
    for (size_t i = 0; i < got.size(); ++i) EXPECT_NEAR(got[i], want[i], 1e-6) << "element " << i;
  }
  test::expect_no_validation_messages(ctx);
}

TEST(GridSample, LeftRightIntoOneVoxelTensor) {
  auto& ctx = test::context();
  for (bool align : {false, true}) {
    run_case(ctx, {2, 5, 13, 17}, {3, 5, 7}, align, "odd");
    run_case(ctx, {1, 32, 32, 32}, {8, 16, 24}, align, "model_like");
    run_case(ctx, {3, 1, 1, 9}, {1, 1, 67}, align, "one_row_map");
  }
}

TEST(GridSample, SplitUnderLowBindLimit) {
  auto& ctx = test::small_bind_context();                                         // 16384-texel bindings
  run_case(ctx, {60, 3, 10, 10}, {3, 4, 5}, false, "samples_per_dispatch", 4);    // feat 300 per sample
  run_case(ctx, {1, 8, 40, 40}, {10, 20, 20}, true, "channels_per_dispatch", 4);  // P = 4000, plane 1600
  run_case(ctx, {2, 4, 40, 50}, {4, 30, 80}, false, "points_per_dispatch", 8);    // grid 19200 per sample
}

TEST(GridSample, RejectsBadShapes) {
  auto& ctx = test::context();
  auto feat = vk::Tensor::create(ctx, {1, 4, 8, 8}, "feat"),
       grid = vk::Tensor::create(ctx, {1, 60, 2}, "grid");
  auto out = vk::Tensor::create(ctx, {1, 8, 3, 4, 5}, "out"),
       bad = vk::Tensor::create(ctx, {1, 8, 3, 4, 6}, "bad");
  auto grid3 = vk::Tensor::create(ctx, {1, 60, 3}, "grid3");
  vk::Recorder rec(ctx);
  EXPECT_THROW(ops::grid_sample(ctx, rec, feat, grid, bad, false), Error);
  EXPECT_THROW(ops::grid_sample(ctx, rec, feat, grid3, out, false), Error);
  EXPECT_THROW(ops::grid_sample(ctx, rec, feat, grid, out, false, 5), Error);  // channels [5, 9) of 8
  EXPECT_NO_THROW(ops::grid_sample(ctx, rec, feat, grid, out, false, 4));
}
