// ops/stereo_cost (photometric cost of point sets moved along rays) on the device against stereo_cost_reference;
// the reference against hand-computed values.
#include <gtest/gtest.h>

#include <cmath>

#include "ops/ops_test.hpp"
#include "snvc/error.hpp"
#include "snvc/ops/stereo_cost.hpp"

using namespace snvc;

namespace {

// P = [[f, 0, cx, tx], [0, f, cy, 0], [0, 0, 1, 0]], row-major.
std::array<double, 12> camera(double f, double cx, double cy, double tx) {
  return {f, 0, cx, tx, 0, f, cy, 0, 0, 0, 1, 0};
}

}  // namespace

TEST(StereoCostReference, HandComputed) {
  // 4 x 3 images; left(x, y) = x + 10 y, right = 0. P2 = P3 = [I | 0] with f = 1: a point (x, y, z) lands on
  // (x / z, y / z). The point (1, 1, 2) at offset 0 lands on (0.5, 0.5): bilinear 0.5 + 5 = 5.5.
  const int W = 4, H = 3;
  std::vector<float> left(W * H), right(W * H, 0.0f);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) left[y * W + x] = static_cast<float>(x + 10 * y);
  ops::StereoCostGeometry g;
  g.P2 = g.P3 = camera(1, 0, 0, 0);
  g.lam0 = 0, g.step = 1, g.offsets = 2;  // offset 1 moves the point by u = (0, 0, 1): (1, 1, 3) -> (1/3, 1/3)
  const std::vector<float> pts{1, 1, 2, 0, 100, 0, 2, 0};  // the second point lands at u = 50: outside
  // Box 0: the first point only. Box 1: both points, 50 % inside (>= 30 %). Box 2: both, but 60 % required.
  const std::vector<float> boxes{0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 2, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0};
  const auto c = ops::stereo_cost_reference(left, right, W, H, pts, boxes, g);
  ASSERT_EQ(c.size(), 4u);
  EXPECT_FLOAT_EQ(c[0], 5.5f);
  EXPECT_FLOAT_EQ(c[1], 1.0f / 3 + 10.0f / 3);
  EXPECT_FLOAT_EQ(c[2], 5.5f);  // the outside point does not count
  g.min_inside = 0.6;
  const auto strict = ops::stereo_cost_reference(left, right, W, H, pts, boxes, g);
  EXPECT_EQ(strict[2], -1.0f);
  // An offset that puts a point nearer than 0.5 m: no cost.
  g.min_inside = 0.3, g.lam0 = -1.7, g.offsets = 1;
  EXPECT_EQ(ops::stereo_cost_reference(left, right, W, H, pts, {0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0}, g)[0], -1.0f);
}

TEST(StereoCostReference, SecondImageDisplacedOrFixed) {
  // left(x, y) = x + 10 y, right(x, y) = 2 x; P2 = P3 = [I | 0], f = 1. The point (1, 1, 2), u = (0, 0, 1),
  // d = (1, 0, 0): offset 0: left at (0.5, 0.5) = 5.5, right at (1, 1, 2) + d -> (1, 0.5) = 2: 3.5. Offset 1:
  // left at (1, 1, 3) -> (1/3, 1/3) = 11/3; right at (1, 1, 3) + d -> (2/3, 1/3) = 4/3, or, second_fixed, still
  // at (1, 0.5) = 2.
  const int W = 4, H = 3;
  std::vector<float> left(W * H), right(W * H);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) left[y * W + x] = static_cast<float>(x + 10 * y), right[y * W + x] = 2.0f * x;
  ops::StereoCostGeometry g;
  g.P2 = g.P3 = camera(1, 0, 0, 0);
  g.lam0 = 0, g.step = 1, g.offsets = 2;
  const std::vector<float> pts{1, 1, 2, 0}, boxes{0, 1, 0, 0, 0, 0, 1, 0, 1, 0, 0, 0};
  const auto moving = ops::stereo_cost_reference(left, right, W, H, pts, boxes, g);
  EXPECT_FLOAT_EQ(moving[0], 3.5f);
  EXPECT_FLOAT_EQ(moving[1], 11.0f / 3 - 4.0f / 3);
  g.second_fixed = true;
  const auto fixed = ops::stereo_cost_reference(left, right, W, H, pts, boxes, g);
  EXPECT_FLOAT_EQ(fixed[0], 3.5f);
  EXPECT_FLOAT_EQ(fixed[1], 11.0f / 3 - 2.0f);
  // A displacement that puts the second point nearer than 0.5 m: no cost.
  EXPECT_EQ(ops::stereo_cost_reference(left, right, W, H, pts, {0, 1, 0, 0, 0, 0, 1, 0, 0, 0, -1.6f, 0}, g)[0], -1.0f);
}

namespace {

// The device against the reference on random images; temporal: the second image's points fixed and displaced.
void expect_device_matches_reference(bool temporal) {
  auto& ctx = test::context();
  const uint32_t seed = test::fresh_seed();
  SCOPED_TRACE(test::seed_note(seed));
  std::mt19937 rng(seed);
  const int W = 97, H = 45;
  std::uniform_real_distribution<float> grey(0, 255), unit(0, 1);
  std::vector<float> left(W * H), right(W * H);
  for (auto& v : left) v = grey(rng);
  for (auto& v : right) v = grey(rng);
  // Points in front of a KITTI-like pair scaled to the image, placed so that at every offset they land at least
  // 3 px inside both images (x/z, y/z small, z >= 5 m): a projection within fp32 rounding of a border could count
  // on one side and not on the other. Outside and too near are separate boxes.
  ops::StereoCostGeometry g;
  g.P2 = camera(60, 48, 22, 0);
  g.P3 = camera(60, 48, 22, -60 * 0.54);
  g.lam0 = -1.0, g.step = 0.05, g.offsets = 41;
  g.second_fixed = temporal;
  std::vector<float> pts, boxes;
  auto add_box = [&](int n, auto point, float ux) {
    const float first = static_cast<float>(pts.size() / 4), uz = 1.0f, nrm = std::sqrt(ux * ux + uz * uz);
    for (int i = 0; i < n; ++i) {
      const auto p = point();
      pts.insert(pts.end(), {p[0], p[1], p[2], 0});
    }
    // temporal: a move of up to 0.3 m back to the previous frame, keeping the points >= 3 px inside
    const float dx = temporal ? 0.3f * (unit(rng) - 0.5f) : 0.0f, dz = temporal ? 0.3f * (unit(rng) - 0.5f) : 0.0f;
    boxes.insert(boxes.end(), {first, static_cast<float>(n), 0, 0, ux / nrm, 0, uz / nrm, 0, dx, 0, dz, 0});
  };
  auto inside = [&] {
    const float z = 6 + 3 * unit(rng);
    return std::array<float, 3>{(unit(rng) - 0.5f) * 0.8f * z, (unit(rng) - 0.5f) * 0.5f * z, z};
  };
  for (int n : {1, 63, 64, 65, 300}) add_box(n, inside, unit(rng) - 0.5f);
  add_box(20, [&] { return std::array<float, 3>{3.0f * 7, 0, 7}; }, 0.0f);  // u = 228: outside at every offset
  add_box(5, [&] { return std::array<float, 3>{0, 0, 1.33f}; }, 0.0f);      // z < 0.5 m below offset -0.83
  const int64_t B = static_cast<int64_t>(boxes.size() / 12);
  auto tl = test::upload(ctx, {H, W}, left, "left"), tr = test::upload(ctx, {H, W}, right, "right");
  auto tp = test::upload(ctx, {static_cast<int64_t>(pts.size() / 4), 4}, pts, "points");
  auto tb = test::upload(ctx, {B, 12}, boxes, "boxes");
  auto out = test::poisoned(ctx, {B, g.offsets});
  vk::Recorder rec(ctx);
  ops::stereo_cost(ctx, rec, tl, tr, tp, tb, out, g);
  rec.submit_and_wait();
  const auto got = out.download(ctx);
  const auto want = ops::stereo_cost_reference(left, right, W, H, pts, boxes, g);
  ASSERT_EQ(got.size(), want.size());
  size_t none = 0, compared = 0;
  for (size_t i = 0; i < got.size(); ++i) {
    ASSERT_EQ(got[i] < 0, want[i] < 0) << "entry " << i << ": " << got[i] << " vs " << want[i];
    if (want[i] < 0) {
      EXPECT_EQ(got[i], -1.0f);
      ++none;
      continue;
    }
    // fp32 projection against double: ~3e-5 px at these coordinates, on random texels whose neighbours differ by
    // up to 255 grey levels, so up to ~0.008 grey levels per point (a one-point box shows it unaveraged).
    EXPECT_NEAR(got[i], want[i], 0.02) << "entry " << i;
    ++compared;
  }
  // The outside box at every offset; the near one below -0.83 (z < 0.5 m) and where its right projection leaves
  // the image (z < 0.68 m); the five others everywhere.
  EXPECT_GE(none, static_cast<size_t>(g.offsets) + 4u);
  EXPECT_GE(compared, static_cast<size_t>(5 * g.offsets));
  test::expect_no_validation_messages(ctx);
}

}  // namespace

TEST(StereoCost, MatchesReference) { expect_device_matches_reference(false); }

TEST(StereoCost, MatchesReferenceWithTheSecondImageFixed) { expect_device_matches_reference(true); }

TEST(StereoCost, ShapeErrors) {
  auto& ctx = test::context();
  auto img = test::upload(ctx, {4, 5}, std::vector<float>(20, 0.0f), "img");
  auto pts = test::upload(ctx, {1, 4}, {0, 0, 5, 0}, "pts");
  auto boxes = test::upload(ctx, {1, 12}, {0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0}, "boxes");
  ops::StereoCostGeometry g;
  g.offsets = 3;
  auto cost = test::poisoned(ctx, {1, 3});
  vk::Recorder rec(ctx);
  auto bad_pts = test::upload(ctx, {1, 3}, {0, 0, 5}, "bad_pts");
  EXPECT_THROW(ops::stereo_cost(ctx, rec, img, img, bad_pts, boxes, cost, g), Error);
  auto other = test::upload(ctx, {5, 4}, std::vector<float>(20, 0.0f), "other");
  EXPECT_THROW(ops::stereo_cost(ctx, rec, img, other, pts, boxes, cost, g), Error);
  g.offsets = 4;
  EXPECT_THROW(ops::stereo_cost(ctx, rec, img, img, pts, boxes, cost, g), Error);
  g.offsets = 3;
  auto old_layout = test::upload(ctx, {1, 8}, {0, 1, 0, 0, 0, 0, 1, 0}, "old_layout");
  EXPECT_THROW(ops::stereo_cost(ctx, rec, img, img, pts, old_layout, cost, g), Error);
}
