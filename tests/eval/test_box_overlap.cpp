// Box overlaps: closed-form cases (worked out in the comments), and the rotated-rectangle intersection
// against two independent computations on random boxes: a vertex-collection algorithm written here (points of
// each box inside the other + edge crossings, sorted by angle) and OpenCV's rotatedRectangleIntersection.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

#include "common/seed.hpp"
#include "snvc/eval/box_overlap.hpp"

using namespace snvc::eval;
using snvc::kitti::Object;

namespace {

Object box3d(double x, double y, double z, double h, double w, double l, double ry) {
  Object o;
  o.type = "Car";
  o.x = x, o.y = y, o.z = z, o.h = h, o.w = w, o.l = l, o.ry = ry;
  return o;
}

Object box2d(double x1, double y1, double x2, double y2) {
  Object o;
  o.type = "Car";
  o.box2d = {x1, y1, x2, y2};
  return o;
}

// --- independent intersection: vertex collection --------------------------------------------------------
double cross(const Point2& o, const Point2& a, const Point2& b) {
  return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
}

bool inside_convex(const Quad& q, const Point2& p) {
  bool pos = false, neg = false;
  for (int i = 0; i < 4; ++i) {
    const double c = cross(q[i], q[(i + 1) % 4], p);
    if (c > 1e-12) pos = true;
    if (c < -1e-12) neg = true;
  }
  return !(pos && neg);
}

double vertex_collection_area(const Quad& a, const Quad& b) {
  std::vector<Point2> pts;
  for (const auto& p : a)
    if (inside_convex(b, p)) pts.push_back(p);
  for (const auto& p : b)
    if (inside_convex(a, p)) pts.push_back(p);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) {
      const Point2 &p = a[i], &p2 = a[(i + 1) % 4], &q = b[j], &q2 = b[(j + 1) % 4];
      const double rx = p2[0] - p[0], ry = p2[1] - p[1], sx = q2[0] - q[0], sy = q2[1] - q[1];
      const double den = rx * sy - ry * sx;
      if (std::abs(den) < 1e-15) continue;  // parallel edges: their shared points are corners, found above
      const double t = ((q[0] - p[0]) * sy - (q[1] - p[1]) * sx) / den;
      const double u = ((q[0] - p[0]) * ry - (q[1] - p[1]) * rx) / den;
      if (t >= 0 && t <= 1 && u >= 0 && u <= 1) pts.push_back({p[0] + t * rx, p[1] + t * ry});
    }
  if (pts.size() < 3) return 0;
  Point2 c{0, 0};
  for (const auto& p : pts) c[0] += p[0] / pts.size(), c[1] += p[1] / pts.size();
  std::sort(pts.begin(), pts.end(), [&](const Point2& p, const Point2& q) {
    return std::atan2(p[1] - c[1], p[0] - c[0]) < std::atan2(q[1] - c[1], q[0] - c[0]);
  });
  double area = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    const auto& p = pts[i];
    const auto& q = pts[(i + 1) % pts.size()];
    area += p[0] * q[1] - q[0] * p[1];
  }
  return std::abs(area) / 2;
}

// OpenCV: a RotatedRect's width axis points along (cos angle, sin angle); the devkit's length axis along
// (cos ry, -sin ry) in the (x, z) plane, so angle = -ry.
double opencv_area(double x, double z, double l, double w, double ry, double x2, double z2, double l2,
                   double w2, double ry2) {
  const cv::RotatedRect a({static_cast<float>(x), static_cast<float>(z)},
                          {static_cast<float>(l), static_cast<float>(w)},
                          static_cast<float>(-ry * 180 / M_PI));
  const cv::RotatedRect b({static_cast<float>(x2), static_cast<float>(z2)},
                          {static_cast<float>(l2), static_cast<float>(w2)},
                          static_cast<float>(-ry2 * 180 / M_PI));
  std::vector<cv::Point2f> pts;
  if (cv::rotatedRectangleIntersection(a, b, pts) == cv::INTERSECT_NONE || pts.size() < 3) return 0;
  std::vector<cv::Point2f> hull;
  cv::convexHull(pts, hull);
  return cv::contourArea(hull);
}

}  // namespace

TEST(ImageOverlap, ClosedForm) {
  // [100,200]^2 vs [100,170]x[100,200]: intersection 7000, union 10000 -> exactly 0.7 (all values exact).
  EXPECT_EQ(image_overlap(box2d(100, 100, 170, 200), box2d(100, 100, 200, 200)), 0.7);
  // Half-overlapping equal squares of side 10: intersection 50, union 150 -> 1/3.
  EXPECT_DOUBLE_EQ(image_overlap(box2d(0, 0, 10, 10), box2d(5, 0, 15, 10)), 1.0 / 3);
  // Criterion "first box": a 10x10 detection half inside a DontCare area -> 0.5, whatever the area's size.
  EXPECT_DOUBLE_EQ(image_overlap(box2d(0, 0, 10, 10), box2d(5, -100, 500, 100), Overlap::kFirstBox), 0.5);
  EXPECT_DOUBLE_EQ(image_overlap(box2d(0, 0, 10, 10), box2d(5, 0, 25, 10), Overlap::kSecondBox), 0.25);
  // Touching or disjoint boxes -> 0.
  EXPECT_EQ(image_overlap(box2d(0, 0, 10, 10), box2d(10, 0, 20, 10)), 0.0);
  EXPECT_EQ(image_overlap(box2d(0, 0, 10, 10), box2d(30, 30, 40, 40)), 0.0);
}

TEST(BevCorners, DevkitConvention) {
  // ry = pi/2: rotation [[c, s], [-s, c]] = [[0, 1], [-1, 0]]; corner (l/2, w/2) = (2, 1) -> (1, -2) + (x,
  // z).
  const Quad q = bev_corners(10, 20, 4, 2, M_PI / 2);
  EXPECT_NEAR(q[0][0], 11, 1e-12);
  EXPECT_NEAR(q[0][1], 18, 1e-12);
  // (l/2, -w/2) = (2, -1) -> (-1, -2).
  EXPECT_NEAR(q[1][0], 9, 1e-12);
  EXPECT_NEAR(q[1][1], 18, 1e-12);
  // ry = 0: axis-aligned, length along x.
  const Quad r = bev_corners(0, 0, 4, 2, 0);
  EXPECT_EQ(r[0], (Point2{2, 1}));
  EXPECT_EQ(r[2], (Point2{-2, -1}));
}

TEST(BevOverlap, ClosedForm) {
  // Identical boxes -> 1.
  EXPECT_NEAR(bev_overlap(box3d(1, 1.6, 20, 1.5, 1.6, 3.9, 0.7), box3d(1, 1.6, 20, 1.5, 1.6, 3.9, 0.7)), 1.0,
              1e-12);
  // A 4 x 2 box and the same box turned by 90 degrees: intersection 2 x 2 = 4, union 8 + 8 - 4 = 12 -> 1/3.
  EXPECT_NEAR(bev_overlap(box3d(0, 0, 10, 1, 2, 4, 0.3), box3d(0, 0, 10, 1, 2, 4, 0.3 + M_PI / 2)), 1.0 / 3,
              1e-12);
  // Unit square and the same square turned by 45 degrees: the intersection is a regular octagon, the square
  // minus four right isosceles corner triangles of area ((sqrt2 - 1) / 2)^2 each: 1 - (3 - 2 sqrt2) =
  // 2 (sqrt2 - 1); IoU = 2 (sqrt2 - 1) / (2 - 2 (sqrt2 - 1)) = 1 / sqrt2.
  EXPECT_NEAR(bev_overlap(box3d(3, 0, 7, 1, 1, 1, 0.2), box3d(3, 0, 7, 1, 1, 1, 0.2 + M_PI / 4)),
              1 / std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(
      convex_quad_intersection_area(bev_corners(3, 7, 1, 1, 0.2), bev_corners(3, 7, 1, 1, 0.2 + M_PI / 4)),
      2 * (std::sqrt(2.0) - 1), 1e-12);
  // A box l x w moved by d along its own heading (cos ry, -sin ry) in (x, z): IoU = (l - d) / (l + d) for any
  // ry. Moving along (cos ry, +sin ry) instead (the other rotation sense) would give a different overlap
  // unless ry is a multiple of pi/2, so this also pins the devkit's rotation convention.
  for (double ry : {0.0, 0.4, 1.1, -2.5, 3.0}) {
    const double l = 4.2, w = 1.7, d = 0.9;
    const Object a = box3d(5, 1.6, 30, 1.5, w, l, ry);
    const Object b = box3d(5 + d * std::cos(ry), 1.6, 30 - d * std::sin(ry), 1.5, w, l, ry);
    EXPECT_NEAR(bev_overlap(b, a), (l - d) / (l + d), 1e-12) << "ry " << ry;
    const Object wrong = box3d(5 + d * std::cos(ry), 1.6, 30 + d * std::sin(ry), 1.5, w, l, ry);
    if (std::abs(std::sin(2 * ry)) > 0.1) {
      EXPECT_GT(std::abs(bev_overlap(wrong, a) - (l - d) / (l + d)), 1e-3) << "ry " << ry;
    }
  }
  // Far apart -> 0; criterion "first box": a 1 x 1 box fully inside a 4 x 4 box -> 1.
  EXPECT_EQ(bev_overlap(box3d(0, 0, 10, 1, 2, 4, 0), box3d(50, 0, 10, 1, 2, 4, 0)), 0.0);
  EXPECT_NEAR(bev_overlap(box3d(0, 0, 10, 1, 1, 1, 0.5), box3d(0, 0, 10, 1, 4, 4, 0), Overlap::kFirstBox),
              1.0, 1e-12);
}

TEST(Box3dOverlap, BottomCentreYDown) {
  // Same footprint A (4 x 2 = 8); ground truth spans y in [y - h, y] = [0, 2]; detection y = 2.5, h = 1 spans
  // [1.5, 2.5]: vertical overlap 0.5, IoU = 0.5 A / (2 A + 1 A - 0.5 A) = 0.2. (Centre or y-up conventions
  // would give overlap 1 and IoU 0.5.)
  const Object gt = box3d(0, 2.0, 15, 2.0, 2, 4, 0.3);
  const Object det = box3d(0, 2.5, 15, 1.0, 2, 4, 0.3);
  EXPECT_NEAR(box3d_overlap(det, gt), 0.2, 1e-12);
  // Criterion "first box": intersection / detection volume = 0.5 A / 1 A.
  EXPECT_NEAR(box3d_overlap(det, gt, Overlap::kFirstBox), 0.5, 1e-12);
  // Stacked without vertical overlap -> 0 even with identical footprints.
  EXPECT_EQ(box3d_overlap(box3d(0, -0.5, 15, 1.0, 2, 4, 0.3), gt), 0.0);
  // Rotated by 90 degrees (BEV intersection 4 of 8 + 8 - 4) and identical heights: 3D IoU = BEV IoU = 1/3.
  EXPECT_NEAR(box3d_overlap(box3d(0, 2, 15, 2, 2, 4, 0.3 + M_PI / 2), gt), 1.0 / 3, 1e-12);
}

TEST(BevOverlap, MatchesIndependentIntersectionsOnRandomBoxes) {
  const unsigned seed = test::fresh_seed();
  SCOPED_TRACE("seed " + std::to_string(seed) + " (rerun with SNVC_TEST_SEED)");
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> pos(-4, 4), dim(0.3, 5), ang(-M_PI, M_PI), u(0, 1);
  int overlapping = 0;
  for (int k = 0; k < 3000; ++k) {
    const double x = pos(rng), z = pos(rng), l = dim(rng), w = dim(rng), ry = ang(rng);
    double x2 = x + pos(rng) * 0.7, z2 = z + pos(rng) * 0.7, l2 = dim(rng), w2 = dim(rng), ry2 = ang(rng);
    if (u(rng) < 0.15) ry2 = ry + (u(rng) < 0.5 ? 0 : M_PI / 2);  // parallel edges
    if (u(rng) < 0.05) x2 = x, z2 = z, l2 = l, w2 = w;            // identical footprints
    const Quad a = bev_corners(x, z, l, w, ry), b = bev_corners(x2, z2, l2, w2, ry2);
    const double mine = convex_quad_intersection_area(a, b);
    EXPECT_NEAR(mine, vertex_collection_area(a, b), 1e-9 * (1 + l * w)) << "box " << k;
    // OpenCV's rotatedRectangleIntersection works in float and merges nearby vertices: a rough cross-check only
    // (seed 2779943618, box 548: 1.2934897 against 1.2998168, 0.5% off, where the exact vertex collection above
    // agrees to 1e-9), hence 1% of the box area.
    EXPECT_NEAR(mine, opencv_area(x, z, l, w, ry, x2, z2, l2, w2, ry2), 1e-2 * (1 + l * w)) << "box " << k;
    EXPECT_NEAR(mine, convex_quad_intersection_area(b, a), 1e-9 * (1 + l * w)) << "box " << k;  // symmetric
    EXPECT_LE(mine, std::min(l * w, l2 * w2) * (1 + 1e-12));
    if (mine > 0) ++overlapping;
  }
  EXPECT_GT(overlapping, 1000);  // the sample really exercises intersections
}
