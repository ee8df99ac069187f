// refine/stereo_align against an independent renderer: a textured cuboid ray-traced into a rectified stereo pair
// (KITTI's intrinsics and baseline) in front of a textured wall. The box's true position is known, so the aligned
// offset is checked against it, not against the aligner's own output. Also: the face sampling and best_offset.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>

#include "common/vk_test.hpp"
#include "snvc/error.hpp"
#include "snvc/refine/stereo_align.hpp"

using namespace snvc;

namespace {

constexpr double kF = 721.5377, kCu = 609.5593, kCv = 172.854, kBase = 0.54;
constexpr int kW = 1242, kH = 375;

kitti::Calib pair_calib() {
  kitti::Calib c;
  for (auto& P : c.P) P << kF, 0, kCu, 0, 0, kF, kCv, 0, 0, 0, 1, 0;
  c.P[3](0, 3) = -kF * kBase;  // the right camera sits kBase metres to the right
  return c;
}

Eigen::Matrix3d rot(double ry) {
  Eigen::Matrix3d R;
  R << std::cos(ry), 0, std::sin(ry), 0, 1, 0, -std::sin(ry), 0, std::cos(ry);
  return R;
}

// The grey level of a surface point in the box's frame: stripes at several scales, the same from either camera.
double texture(const Eigen::Vector3d& p) {
  return 128 + 40 * std::sin(7.0 * p.x() + 3.0 * p.y()) + 35 * std::sin(11.0 * p.z() - 5.0 * p.y()) +
         25 * std::sin(17.0 * (p.x() + p.z()));
}

// Ray-trace the cuboids (slab test in each one's frame; the nearest hit is seen) and a wall at z = 60 m seen by
// camera P, 2 x 2 samples per pixel.
cv::Mat render(const Eigen::Matrix<double, 3, 4>& P, const std::vector<geometry::Box3d>& boxes) {
  const Eigen::Matrix3d Kinv = P.leftCols<3>().inverse();
  const Eigen::Vector3d C = refine::camera_centre(P);
  cv::Mat img(kH, kW, CV_8UC1);
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u) {
      double acc = 0;
      for (int s = 0; s < 4; ++s) {
        const Eigen::Vector3d ray = Kinv * Eigen::Vector3d(u - 0.25 + 0.5 * (s % 2), v - 0.25 + 0.5 * (s / 2), 1);
        double best = INFINITY, grey = 0;
        for (const auto& b : boxes) {
          const Eigen::Matrix3d R = rot(b.ry);
          const Eigen::Vector3d centre(b.x, b.y - b.h / 2, b.z), half(b.l / 2, b.h / 2, b.w / 2);
          const Eigen::Vector3d o = R.transpose() * (C - centre), d = R.transpose() * ray;
          double tn = -INFINITY, tf = INFINITY;
          for (int a = 0; a < 3; ++a) {
            const double t1 = (-half[a] - o[a]) / d[a], t2 = (half[a] - o[a]) / d[a];
            tn = std::max(tn, std::min(t1, t2)), tf = std::min(tf, std::max(t1, t2));
          }
          if (tn <= tf && tn > 0 && tn < best) best = tn, grey = texture(o + tn * d);
        }
        if (std::isfinite(best)) {
          acc += grey;
        } else {
          const Eigen::Vector3d w = C + (60.0 - C.z()) / ray.z() * ray;
          acc += 100 + 60 * std::sin(0.9 * w.x()) * std::cos(1.3 * w.y());
        }
      }
      img.at<uint8_t>(v, u) = static_cast<uint8_t>(std::clamp(std::lround(acc / 4), 0L, 255L));
    }
  return img;
}
cv::Mat render(const Eigen::Matrix<double, 3, 4>& P, const geometry::Box3d& b) {
  return render(P, std::vector<geometry::Box3d>{b});
}

geometry::Box3d along_ray(geometry::Box3d b, double lam) {
  const Eigen::Vector3d u = Eigen::Vector3d(b.x, b.y - b.h / 2, b.z).normalized();  // P2's centre is the origin
  b.x += lam * u.x(), b.z += lam * u.z();
  return b;
}

// Moved horizontally across the ray from P2's centre through the box's centre (StereoAligner::follow's direction).
geometry::Box3d across_ray(geometry::Box3d b, double mu) {
  const Eigen::Vector3d u = Eigen::Vector3d(b.x, b.y - b.h / 2, b.z).normalized();
  const Eigen::Vector2d n = Eigen::Vector2d(-u.z(), u.x()).normalized();
  b.x += mu * n.x(), b.z += mu * n.y();
  return b;
}

geometry::Box3d box(double x, double z, double l, double ry) {
  geometry::Box3d b;
  b.h = 1.5, b.w = 1.7, b.l = l, b.x = x, b.y = 1.65, b.z = z, b.ry = ry;
  return b;
}

}  // namespace

TEST(StereoAlign, PointsLieOnTheFacesThatFaceTheCameraWithinTheBand) {
  const auto b = box(2.0, 12.0, 4.0, 0.6);
  const auto pts = refine::visible_face_points(b, pair_calib().P[2]);
  ASSERT_GT(pts.size(), 500u);
  const Eigen::Matrix3d R = rot(b.ry);
  const Eigen::Vector3d centre(b.x, b.y - b.h / 2, b.z);
  std::set<long> ends, sides;
  for (const auto& p : pts) {
    const Eigen::Vector3d q = R.transpose() * (p - centre);
    const bool end = std::abs(std::abs(q.x()) - b.l / 2) < 1e-9, side = std::abs(std::abs(q.z()) - b.w / 2) < 1e-9;
    ASSERT_TRUE(end || side);
    EXPECT_LE(q.y(), b.h / 2 - 0.15 * b.h + 1e-9);
    EXPECT_GE(q.y(), b.h / 2 - 0.55 * b.h - 1e-9);
    if (end) ends.insert(std::lround(q.x() * 1e6));
    if (side) sides.insert(std::lround(q.z() * 1e6));
    EXPECT_LE(std::abs(end ? q.z() : q.x()), (end ? b.w : b.l) / 2 * 0.8 + 1e-9);  // the inner 80 %
  }
  // One end face and one side face: those whose outward normal points to the camera.
  ASSERT_EQ(ends.size(), 1u);
  ASSERT_EQ(sides.size(), 1u);
  const Eigen::Vector3d end_centre = R * Eigen::Vector3d(*ends.begin() * 1e-6, 0, 0) + centre;
  EXPECT_LT(end_centre.norm(), (R * Eigen::Vector3d(-*ends.begin() * 1e-6, 0, 0) + centre).norm());
}

TEST(StereoAlign, BestOffsetIsTheParabolasVertex) {
  // Costs of a parabola with its vertex at 0.013 between samples: recovered exactly (to float rounding).
  std::vector<float> c(11);
  for (int k = 0; k < 11; ++k) c[k] = static_cast<float>(3 + 50 * std::pow(-0.1 + 0.02 * k - 0.013, 2));
  EXPECT_NEAR(*refine::best_offset(c.data(), 11, -0.1, 0.02), 0.013, 1e-5);
  c[6] = -1;  // the neighbour has no cost: the sample itself
  c[7] = 0;
  EXPECT_NEAR(*refine::best_offset(c.data(), 11, -0.1, 0.02), 0.04, 1e-12);
  std::vector<float> none(5, -1.0f);
  EXPECT_FALSE(refine::best_offset(none.data(), 5, 0, 1).has_value());
}

TEST(StereoAlign, BestOffsetKeepsToTheWindow) {
  // Offsets -0.1 .. 0.1: the deepest cost at +0.08 lies outside |offset| <= 0.05, so the best inside wins; at the
  // window's edge the neighbour outside is no candidate, so no parabola.
  std::vector<float> c(11, 10.0f);
  c[9] = 1;      // +0.08
  c[3] = 4;      // -0.04, inside
  c[2] = c[4] = 6;
  EXPECT_NEAR(*refine::best_offset(c.data(), 11, -0.1, 0.02), 0.08, 1e-12);
  EXPECT_NEAR(*refine::best_offset(c.data(), 11, -0.1, 0.02, 0.05), -0.04, 1e-12);
  c[2] = 3;      // -0.06, the least cost but outside
  c[3] = 4, c[4] = 5;
  EXPECT_NEAR(*refine::best_offset(c.data(), 11, -0.1, 0.02, 0.05), -0.04, 1e-12);
  EXPECT_NEAR(*refine::best_offset(c.data(), 11, -0.1, 0.02, 0.04), -0.04, 1e-12);  // on the edge: in
  EXPECT_NEAR(*refine::best_offset(c.data(), 11, -0.1, 0.02, 0.01), 0.0, 1e-12);  // the only candidate
  c[5] = -1;
  EXPECT_FALSE(refine::best_offset(c.data(), 11, -0.1, 0.02, 0.01).has_value());
}

TEST(StereoAlign, RecoversTheTrueDepthOfARayTracedCar) {
  auto& ctx = test::context();
  const auto calib = pair_calib();
  refine::StereoAligner aligner(ctx);
  for (const auto& truth : {box(1.5, 9.0, 4.0, 1.45), box(-3.0, 15.0, 4.2, 0.7)}) {
    const cv::Mat left = render(calib.P[2], truth), right = render(calib.P[3], truth);
    std::vector<geometry::Box3d> in;
    const double displaced[] = {-0.45, 0.0, 0.3, 0.6};
    for (double e : displaced) in.push_back(along_ray(truth, e));
    in.push_back(box(40.0, 5.0, 4.0, 0.0));  // outside the image: left alone
    const auto out = aligner.align(left, right, calib, in);
    ASSERT_EQ(out.size(), in.size());
    for (size_t i = 0; i < 4; ++i) {
      SCOPED_TRACE("z " + std::to_string(truth.z) + ", displaced " + std::to_string(displaced[i]) + " m");
      ASSERT_TRUE(out[i].aligned);
      // The numpy prototype comes back to within 2 mm on these scenes; 0.01 m is far below M's residuals
      // (0.16-0.22 m along the ray below 20 m) and leaves room for fp32 costs.
      const auto m = out[i].moved(in[i]);
      EXPECT_NEAR(m.x, truth.x, 0.01);
      EXPECT_NEAR(m.z, truth.z, 0.01);
      EXPECT_EQ(m.y, in[i].y);
      EXPECT_EQ(m.ry, in[i].ry);
    }
    EXPECT_FALSE(out[4].aligned);
    EXPECT_EQ(out[4].offset, 0.0);
  }
  EXPECT_GT(aligner.seconds(), 0.0);
  test::expect_no_validation_messages(ctx);
}

TEST(StereoAlign, AMoveBeyondTheWindowIsNotTaken) {
  // A box 1.5 m off along its ray at z ~ 10.4 m: the default window (0.4 + 0.06 z ~ 1.02 m) stops the move at its
  // edge; with the window off the true depth comes back.
  auto& ctx = test::context();
  const auto calib = pair_calib();
  const auto truth = box(1.5, 9.0, 4.0, 1.45);
  const cv::Mat left = render(calib.P[2], truth), right = render(calib.P[3], truth);
  const std::vector<geometry::Box3d> in{along_ray(truth, 1.5)};
  refine::StereoAligner windowed(ctx);
  const auto w = windowed.align(left, right, calib, in);
  ASSERT_TRUE(w[0].aligned);
  const double limit = windowed.options().window_m + windowed.options().window_per_m * in[0].z;
  EXPECT_LE(std::abs(w[0].offset), limit + 1e-9);
  EXPECT_GT(std::abs(w[0].moved(in[0]).z - truth.z), 0.3);
  refine::StereoAlignOptions o;
  o.window_m = 0;
  refine::StereoAligner open(ctx, o);
  const auto m = open.align(left, right, calib, in)[0].moved(in[0]);
  EXPECT_NEAR(m.x, truth.x, 0.01);
  EXPECT_NEAR(m.z, truth.z, 0.01);
  test::expect_no_validation_messages(ctx);
}

TEST(StereoAlign, HiddenByAndMayOcclude) {
  const auto occ = box(0.0, 10.0, 4.0, 0.0);  // x -2..2, z 9.15..10.85, y 0.15..1.65
  const Eigen::Vector3d C(0, 0, 0);
  EXPECT_TRUE(refine::hidden_by(C, {0, 1.0, 20}, occ, 0.3));     // straight through
  EXPECT_FALSE(refine::hidden_by(C, {5.0, 1.0, 20}, occ, 0.3));  // beside it (x 2.29 at z 9.15)
  EXPECT_FALSE(refine::hidden_by(C, {0, 1.0, 8}, occ, 0.3));     // in front of it
  EXPECT_FALSE(refine::hidden_by(C, {0, 1.0, 9.3}, occ, 0.3));   // enters it within the last 0.3 m
  EXPECT_TRUE(refine::hidden_by(C, {0, 1.0, 9.6}, occ, 0.3));    // enters it 0.45 m before the point
  EXPECT_FALSE(refine::hidden_by(C, {0, -2.0, 20}, occ, 0.3));   // over its roof
  const auto turned = box(0.0, 10.0, 4.0, M_PI / 2);  // length along z: x -0.85..0.85, z 8..12
  EXPECT_FALSE(refine::hidden_by(C, {3.0, 1.0, 20}, turned, 0.3));  // x 1.2 at z 8: beside the turned box
  EXPECT_TRUE(refine::hidden_by(C, {3.0, 1.0, 20}, occ, 0.3));      // x 1.37 at z 9.15: through the other
  EXPECT_FALSE(refine::may_occlude(occ, occ));
  EXPECT_FALSE(refine::may_occlude(box(1.0, 12.5, 4.0, 0.0), occ));  // 2.7 m apart: overlapping hypotheses
  EXPECT_TRUE(refine::may_occlude(box(0.0, 25.0, 4.0, 0.0), occ));
}

TEST(StereoAlign, ACarBehindAnotherAlignsOnItsVisibleFaces) {
  // A car at 16 m mostly hidden behind one at 9 m (the ray-traced pair shows the nearer one in front). With the
  // nearer car as an occluder, the far car's points on it are left out and its displaced box comes back; the
  // nearer car is ignored for itself.
  auto& ctx = test::context();
  const auto calib = pair_calib();
  const auto near = box(-0.8, 9.0, 4.0, 0.1), far = box(0.6, 16.0, 4.2, 0.3);
  const cv::Mat left = render(calib.P[2], {near, far}), right = render(calib.P[3], {near, far});
  refine::StereoAligner aligner(ctx);
  // in[2]: a box entirely in the nearer car's shadow in both views (a false detection behind it)
  const std::vector<geometry::Box3d> in{along_ray(far, 0.5), along_ray(near, -0.3), box(-1.6, 20.0, 4.0, 0.0)};
  const auto open = aligner.align(left, right, calib, in);
  const auto masked = aligner.align(left, right, calib, in, {near, far});
  EXPECT_TRUE(open[2].aligned);
  EXPECT_FALSE(open[2].hidden);
  EXPECT_FALSE(masked[2].aligned);
  EXPECT_TRUE(masked[2].hidden);
  EXPECT_FALSE(masked[0].hidden);
  ASSERT_TRUE(masked[0].aligned);
  ASSERT_TRUE(masked[1].aligned);
  EXPECT_LT(masked[0].points, open[0].points * 3 / 4);
  EXPECT_GE(masked[0].points, 20u);
  EXPECT_EQ(masked[1].points, open[1].points);
  EXPECT_GT(std::abs(open[0].moved(in[0]).z - far.z), 0.3);  // unmasked, the nearer car's texture wins
  const auto m = masked[0].moved(in[0]);
  EXPECT_NEAR(m.x, far.x, 0.02);
  EXPECT_NEAR(m.z, far.z, 0.02);
  EXPECT_NEAR(masked[1].moved(in[1]).z, near.z, 0.01);
  test::expect_no_validation_messages(ctx);
}

TEST(StereoAlign, FollowRecoversTheLateralPositionOfARayTracedCarThatMoved) {
  // Two frames of a moving car (its texture moves with it; the wall behind stays): the previous frame's box is
  // the truth, this frame's box is the new truth displaced across the ray. follow() brings it back across the ray
  // and leaves its depth along the ray (0: the displacement was across it).
  auto& ctx = test::context();
  const auto calib = pair_calib();
  refine::StereoAligner aligner(ctx);
  for (const auto& before : {box(1.5, 9.0, 4.0, 1.45), box(-3.0, 15.0, 4.2, 0.7)}) {
    geometry::Box3d now = before;
    now.x += 0.35, now.z -= 0.9;  // 0.1 s at ~10 m/s towards the camera, drifting right
    const cv::Mat prev = render(calib.P[2], before), cur = render(calib.P[2], now);
    const double displaced[] = {-0.4, 0.0, 0.25};
    std::vector<geometry::Box3d> in, from;
    for (double e : displaced) in.push_back(across_ray(now, e)), from.push_back(before);
    const auto out = aligner.follow(cur, prev, calib, in, from);
    ASSERT_EQ(out.size(), in.size());
    for (size_t i = 0; i < in.size(); ++i) {
      SCOPED_TRACE("z " + std::to_string(now.z) + ", displaced " + std::to_string(displaced[i]) + " m across");
      ASSERT_TRUE(out[i].aligned);
      EXPECT_NEAR(out[i].ray.y(), 0.0, 1e-12);
      // The direction is across the displaced box's own ray, a little off the one it was displaced along: the
      // best a move along it can do is the point of that line nearest the truth (0.02 m off it at -0.4 m).
      const Eigen::Vector2d n(out[i].ray.x(), out[i].ray.z()), off(now.x - in[i].x, now.z - in[i].z);
      const Eigen::Vector2d want = Eigen::Vector2d(in[i].x, in[i].z) + off.dot(n) * n;
      const auto m = out[i].moved(in[i]);
      // 0.01 m: a fraction of a pixel at these depths (1 px = 0.012-0.021 m across the ray)
      EXPECT_NEAR(m.x, want.x(), 0.01);
      EXPECT_NEAR(m.z, want.y(), 0.01);
      EXPECT_EQ(m.y, in[i].y);
    }
  }
  test::expect_no_validation_messages(ctx);
}

TEST(StereoAlign, InputErrors) {
  auto& ctx = test::context();
  refine::StereoAligner aligner(ctx);
  const cv::Mat grey(10, 20, CV_8UC1, cv::Scalar(0)), colour(10, 20, CV_8UC3), smaller(10, 19, CV_8UC1);
  const std::vector<geometry::Box3d> boxes{box(0, 10, 4, 0)};
  EXPECT_THROW(aligner.align(colour, grey, pair_calib(), boxes), Error);
  EXPECT_THROW(aligner.align(grey, smaller, pair_calib(), boxes), Error);
  EXPECT_THROW(aligner.follow(grey, colour, pair_calib(), boxes, boxes), Error);
  try {
    aligner.follow(grey, grey, pair_calib(), boxes, {});
    ADD_FAILURE() << "follow() with no previous boxes did not throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("one previous box"), std::string::npos) << e.what();
  }
  refine::StereoAlignOptions o;
  o.band_lo = 0.6;
  EXPECT_THROW(refine::StereoAligner(ctx, o), Error);
}
