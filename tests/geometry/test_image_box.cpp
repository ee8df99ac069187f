// geometry::image_box against the corners of geometry::box_points (the RoI code's independent corner construction)
// projected one by one.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "common/kitti_camera.hpp"
#include "common/seed.hpp"
#include "snvc/geometry/image_box.hpp"

namespace {

using test::kitti_p2;

TEST(ImageBox, IsTheClippedHullOfTheProjectedCorners) {
  const uint32_t seed = test::fresh_seed();
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  const auto P = kitti_p2();
  for (int i = 0; i < 200; ++i) {
    snvc::kitti::Object o;
    o.h = 1.2 + u(rng), o.w = 1.4 + u(rng), o.l = 3 + 2 * u(rng);
    o.x = -20 + 40 * u(rng), o.y = 1 + u(rng), o.z = 3 + 60 * u(rng), o.ry = -3.14 + 6.28 * u(rng);
    const auto pts = snvc::geometry::box_points(snvc::geometry::box_of(o));
    double u0 = 1e30, v0 = 1e30, u1 = -1e30, v1 = -1e30;
    bool front = false;
    for (int k = 1; k <= 8; ++k) {
      const auto p = snvc::geometry::project(P, pts[static_cast<size_t>(k)]);
      if (p.depth <= 1e-6) continue;
      front = true;
      u0 = std::min(u0, p.uv.x()), u1 = std::max(u1, p.uv.x()), v0 = std::min(v0, p.uv.y()), v1 = std::max(v1, p.uv.y());
    }
    const auto ib = snvc::geometry::image_box(o, P, 1242, 375);
    ASSERT_TRUE(front);
    EXPECT_EQ(ib.visible, u1 >= 0 && u0 < 1242 && v1 >= 0 && v0 < 375);
    const double want[4] = {std::clamp(u0, 0.0, 1241.0), std::clamp(v0, 0.0, 374.0), std::clamp(u1, 0.0, 1241.0),
                            std::clamp(v1, 0.0, 374.0)};
    for (int c = 0; c < 4; ++c) EXPECT_NEAR(ib.box[static_cast<size_t>(c)], want[c], 1e-6) << "box " << i;
  }
}

TEST(ImageBox, BehindTheCameraOrBesideTheImageIsNotVisible) {
  snvc::kitti::Object o;
  o.h = 1.5, o.w = 1.6, o.l = 3.9, o.y = 1.6;
  o.x = 0, o.z = -10;  // behind
  auto ib = snvc::geometry::image_box(o, kitti_p2(), 1242, 375);
  EXPECT_FALSE(ib.visible);
  EXPECT_EQ(ib.box, (std::array<double, 4>{0, 0, 0, 0}));
  o.x = 80, o.z = 10;  // far to the right: u > 5000
  EXPECT_FALSE(snvc::geometry::image_box(o, kitti_p2(), 1242, 375).visible);
  o.x = 0, o.z = 10;
  EXPECT_TRUE(snvc::geometry::image_box(o, kitti_p2(), 1242, 375).visible);
}

}  // namespace
