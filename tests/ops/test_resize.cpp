// ops/resize (bilinear / trilinear, align_corners true and false) on the device against
// resize_linear_reference; both against PyTorch's F.interpolate (fixture from
// tools/fixtures/resize_fixture.py) and the reference against hand-computed values.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <sstream>

#include "ops/ops_test.hpp"
#include "snvc/error.hpp"
#include "snvc/ops/resize.hpp"

using namespace snvc;

namespace {

// Weighted sums of 4 or 8 taps with fp32 weights: rounding only.
constexpr double kTol = 1e-6;

size_t run_case(vk::Context& ctx, const vk::Shape& s, const vk::Shape& os, bool align,
                const std::string& name) {
  const uint32_t seed = test::fresh_seed();
  SCOPED_TRACE(name + " " + vk::shape_str(s) + " -> " + vk::shape_str(os) + (align ? " align" : " no-align") +
               ", " + test::seed_note(seed));
  std::mt19937 rng(seed);
  auto x = test::random_vector(rng, static_cast<size_t>(vk::numel(s)));
  auto tx = test::upload(ctx, s, x);
  auto out = test::poisoned(ctx, os);
  vk::Recorder rec(ctx);
  ops::resize_linear(ctx, rec, tx, out, align);
  rec.submit_and_wait();
  EXPECT_LE(test::rel_err(out.download(ctx), ops::resize_linear_reference(x, s, os, align)), kTol);
  test::expect_no_validation_messages(ctx);
  return rec.dispatches();
}

}  // namespace

TEST(ResizeReference, HandComputed) {
  // [0, 3] along W to 4: align_corners=true: src = d/3 -> 0 1 2 3; false: src = max((d + 0.5)/2 - 0.5, 0) =
  // 0, 0.25, 0.75, 1.25 (i0 = 1 is the last index: i1 = 1) -> 0, 0.75, 2.25, 3.
  EXPECT_EQ(ops::resize_linear_reference({0, 3}, {1, 1, 1, 2}, {1, 1, 1, 4}, true),
            (std::vector<float>{0, 1, 2, 3}));
  EXPECT_EQ(ops::resize_linear_reference({0, 3}, {1, 1, 1, 2}, {1, 1, 1, 4}, false),
            (std::vector<float>{0, 0.75f, 2.25f, 3}));
  // [[1, 2], [3, 4]] to 3x3 with align_corners=true: corners kept, centre 2.5.
  EXPECT_EQ(ops::resize_linear_reference({1, 2, 3, 4}, {1, 1, 2, 2}, {1, 1, 3, 3}, true),
            (std::vector<float>{1, 1.5f, 2, 2, 2.5f, 3, 3, 3.5f, 4}));
  // Trilinear: planes [0] and [8] (1x1 each) to 3 planes of 2x2 (the size-1 H and W axes broadcast): 0, 4, 8.
  EXPECT_EQ(ops::resize_linear_reference({0, 8}, {1, 1, 2, 1, 1}, {1, 1, 3, 2, 2}, true),
            (std::vector<float>{0, 0, 0, 0, 4, 4, 4, 4, 8, 8, 8, 8}));
  // Two channels stay apart; one output row with align_corners=true reads source row 0.
  EXPECT_EQ(ops::resize_linear_reference({1, 2, 3, 4, 5, 6, 7, 8}, {1, 2, 2, 2}, {1, 2, 1, 2}, true),
            (std::vector<float>{1, 2, 5, 6}));
  EXPECT_THROW(ops::resize_linear_reference({1, 2}, {1, 1, 1, 2}, {1, 2, 1, 4}, true), Error);
}

TEST(Resize, MatchesPyTorch) {
  auto t = test::read_fixture(test::source_dir() + "/tests/ops/fixtures/resize.txt");
  auto& ctx = test::context();
  int cases = 0;
  for (int k = 0;; ++k) {
    const std::string c = "case" + std::to_string(k);
    if (!t.count(c + "_in")) break;
    ++cases;
    const auto& in = t[c + "_in"];
    const auto& want = t[c + "_out"];
    ASSERT_EQ(t[c + "_align"].values.size(), 1u);
    const bool align = t[c + "_align"].values[0] != 0;
    SCOPED_TRACE(c + " " + vk::shape_str(in.shape) + " -> " + vk::shape_str(want.shape) +
                 (align ? " align_corners=True" : " align_corners=False"));
    ASSERT_EQ(static_cast<int64_t>(in.values.size()), vk::numel(in.shape));
    ASSERT_EQ(static_cast<int64_t>(want.values.size()), vk::numel(want.shape));
    EXPECT_LE(
        test::rel_err(ops::resize_linear_reference(in.values, in.shape, want.shape, align), want.values),
        1e-6);
    auto tin = test::upload(ctx, in.shape, in.values, "in");
    auto out = test::poisoned(ctx, want.shape, "resized");
    vk::Recorder rec(ctx);
    ops::resize_linear(ctx, rec, tin, out, align);
    rec.submit_and_wait();
    const auto got = out.download(ctx);
    EXPECT_LE(test::rel_err(got, want.values), 1e-6);
    for (size_t i = 0; i < got.size(); ++i) EXPECT_NEAR(got[i], want.values[i], 2e-6) << "element " << i;
  }
  EXPECT_EQ(cases, 8);
  test::expect_no_validation_messages(ctx);
}

TEST(Resize, Bilinear) {
  auto& ctx = test::context();
  run_case(ctx, {1, 32, 1, 4}, {1, 32, 96, 312}, true, "spp_branch1");
  run_case(ctx, {1, 4, 6, 19}, {1, 4, 96, 312}, true, "spp_branch3");
  run_case(ctx, {2, 3, 3, 9}, {2, 3, 37, 301}, true, "odd_up");
  run_case(ctx, {1, 5, 6, 19}, {1, 5, 29, 70}, false, "odd_up_no_align");
  run_case(ctx, {2, 3, 40, 61}, {2, 3, 13, 17}, false, "down_no_align");
  run_case(ctx, {1, 2, 9, 300}, {1, 2, 9, 300}, true, "identity");
  run_case(ctx, {3, 1, 7, 1}, {3, 1, 1, 5}, true, "size1_axes");
}

TEST(Resize, Trilinear) {
  auto& ctx = test::context();
  run_case(ctx, {1, 1, 5, 7, 9}, {1, 1, 19, 29, 37}, true, "depth_head_like");
  run_case(ctx, {1, 1, 12, 24, 78}, {1, 1, 48, 96, 312}, true, "depth_head_quarter");
  run_case(ctx, {1, 2, 6, 5, 7}, {1, 2, 3, 11, 300}, false, "mixed_no_align");
  run_case(ctx, {2, 3, 1, 4, 5}, {2, 3, 4, 4, 9}, true, "size1_planes");
  run_case(ctx, {1, 2, 7, 3, 4}, {1, 2, 7, 6, 8}, false, "planes_unchanged");
}

TEST(Resize, SplitUnderLowBindLimit) {
  auto& ctx = test::small_bind_context();  // 16381 elements per binding
  EXPECT_GT(run_case(ctx, {4, 8, 5, 6}, {4, 8, 20, 30}, true, "plane_slabs"), 1u);   // 600 per plane, 19200
  EXPECT_GT(run_case(ctx, {1, 3, 12, 39}, {1, 3, 96, 312}, true, "row_boxes"), 3u);  // 29952 per plane
  EXPECT_GT(run_case(ctx, {1, 2, 7, 13}, {1, 2, 90, 200}, false, "row_boxes_no_align"), 2u);
  EXPECT_GT(run_case(ctx, {1, 1, 2, 3000}, {1, 1, 3, 20000}, true, "row_pieces"), 3u);  // rows of 20000
  EXPECT_GT(run_case(ctx, {1, 1, 1, 17000}, {1, 1, 2, 9000}, false, "input_row_pieces"), 2u);
  EXPECT_GT(run_case(ctx, {1, 1, 6, 12, 39}, {1, 1, 24, 48, 156}, true, "trilinear_slabs"),
            1u);  // 7488 per plane
  EXPECT_GT(run_case(ctx, {2, 1, 3, 12, 39}, {2, 1, 5, 96, 312}, true, "trilinear_rows"), 10u);
  EXPECT_GT(run_case(ctx, {1, 1, 3, 1, 9000}, {1, 1, 4, 1, 9001}, false, "trilinear_pieces"), 4u);
}

TEST(Resize, RejectsBadShapes) {
  auto& ctx = test::context();
  auto in = vk::Tensor::create(ctx, {1, 2, 3, 4}, "in");
  auto out_c = vk::Tensor::create(ctx, {1, 3, 6, 8}, "out_c"),
       out_r = vk::Tensor::create(ctx, {1, 2, 1, 6, 8}, "out_r");
  auto in3 = vk::Tensor::create(ctx, {2, 3}, "in3"), out3 = vk::Tensor::create(ctx, {2, 6}, "out3");
  vk::Recorder rec(ctx);
  EXPECT_THROW(ops::resize_linear(ctx, rec, in, out_c, true), Error);
  EXPECT_THROW(ops::resize_linear(ctx, rec, in, out_r, true), Error);
  EXPECT_THROW(ops::resize_linear(ctx, rec, in3, out3, false), Error);
  EXPECT_EQ(rec.dispatches(), 0u);
}
