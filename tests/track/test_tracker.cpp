// The tracker's host-side pieces: the ground-plane Kalman filter, association, births, ends, re-identification and
// V's measurements; the bundled sequence's ground truth as the detector, scored by the TrackEval port.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <map>
#include <random>
#include <set>

#include "common/error_of.hpp"
#include "common/kitti_camera.hpp"
#include "common/seed.hpp"
#include "snvc/eval/tracking_eval.hpp"
#include "snvc/kitti/calib.hpp"
#include "snvc/kitti/tracking.hpp"
#include "snvc/track/ground_kalman.hpp"
#include "snvc/track/tracker.hpp"

namespace {

using snvc::kitti::Object;
using snvc::track::GroundKalman;
using snvc::track::Tracker;
using snvc::track::TrackerOptions;

const std::string kSeq = std::string(SNVC_SOURCE_DIR) + "/tests/data/sample_sequence/training";

Object car(double x, double z, double score = 0.9, double ry = 0) {
  Object o;
  o.type = "Car";
  o.h = 1.5, o.w = 1.6, o.l = 3.9;
  o.x = x, o.y = 1.6, o.z = z, o.ry = ry;
  o.score = score;
  return o;
}

using test::kitti_p2;

TEST(TrackKalman, ConstantVelocityIsLearnedFromNoisyPositions) {
  const uint32_t seed = test::fresh_seed();
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, 0.1);
  const Eigen::Matrix2d R = Eigen::Matrix2d::Identity() * 0.01;
  snvc::track::MotionNoise calm;
  calm.accel_sigma = 0.5;  // a truly constant velocity: a filter that expects little acceleration
  GroundKalman kf(Eigen::Vector2d(1, 20), R, calm);
  for (int k = 1; k <= 40; ++k) {
    const double t = 0.1 * k;
    kf.predict(0.1);
    kf.update(Eigen::Vector2d(1 + 2 * t + noise(rng), 20 - 8 * t + noise(rng)), R);
  }
  // Truth (2, -8) m/s; 40 positions with 0.1 m noise over 4 s pin the velocity to ~0.1 m/s (0 failures in 3000
  // seeds at these bounds).
  EXPECT_NEAR(kf.velocity().x(), 2, 0.6);
  EXPECT_NEAR(kf.velocity().y(), -8, 0.6);
  EXPECT_NEAR(kf.position().x(), 1 + 2 * 4.0, 0.3);
  EXPECT_NEAR(kf.position().y(), 20 - 8 * 4.0, 0.3);
  // Prediction without measurements widens the position uncertainty; the covariance stays symmetric.
  const double before = kf.position_covariance().trace();
  kf.predict(0.5);
  EXPECT_GT(kf.position_covariance().trace(), before);
  EXPECT_LT((kf.covariance() - kf.covariance().transpose()).norm(), 1e-12);
}

TEST(TrackKalman, RayCovarianceLiesAlongTheViewingRay) {
  const Eigen::Vector2d p(6, 8);  // the ray (0.6, 0.8)
  const Eigen::Matrix2d C = snvc::track::ray_covariance(p, 0.1, 1.0);
  const Eigen::Vector2d along(0.6, 0.8), across(0.8, -0.6);
  EXPECT_NEAR(along.dot(C * along), 1.0, 1e-12);
  EXPECT_NEAR(across.dot(C * across), 0.01, 1e-12);
  EXPECT_NEAR(across.dot(C * along), 0.0, 1e-12);
  GroundKalman kf(Eigen::Vector2d(6, 8), C, {});
  // A measurement 1 m off along the ray is far more plausible than 1 m across it.
  EXPECT_LT(kf.mahalanobis2(p + along, C), kf.mahalanobis2(p + across, C));
}

TEST(Tracker, OneCarKeepsItsIdAcrossMissedKeyFramesAndEndsAfterTooMany) {
  TrackerOptions opt;
  for (int gap : {1, 2, 3}) {
    SCOPED_TRACE("missed key frames " + std::to_string(gap));
    Tracker tr(opt, kitti_p2(), 1242, 375);
    std::set<int> ids;
    int rows = 0;
    for (int f = 0; f < 20; ++f) {
      tr.next_frame();
      const double z = 30 - 0.5 * f;  // 5 m/s towards the camera
      const bool missed = f >= 5 && f < 5 + gap;
      tr.add_detections(missed ? std::vector<Object>{} : std::vector<Object>{car(2, z)});
      for (const auto& r : tr.frame_output()) {
        ids.insert(r.track_id);
        ++rows;
        EXPECT_NEAR(r.object.z, z, 0.3);
        EXPECT_EQ(r.frame, f);
      }
    }
    // Up to max_detector_misses (2) missed key frames: the same id when found again; 3: a new track.
    EXPECT_EQ(ids.size(), gap <= opt.max_detector_misses ? 1u : 2u);
    EXPECT_EQ(rows, 20 - gap);  // hidden on the frames it was missed
  }
}

TEST(Tracker, BirthsNeedTheScoreAndNoDuplicateOfALiveTrack) {
  TrackerOptions opt;
  opt.birth_score = 0.5;
  Tracker tr(opt, kitti_p2(), 1242, 375);
  tr.next_frame();
  tr.add_detections({car(0, 20, 0.4), car(5, 25, 0.6), car(5.5, 25.3, 0.55)});
  // 0.4 < birth score; the 0.55 box lies 0.58 m from the 0.6 one, within the birth clearance.
  ASSERT_EQ(tr.tracks().size(), 1u);
  EXPECT_NEAR(tr.tracks()[0].kf.position().x(), 5, 1e-12);
  // Below min_score (0.3 by default) a box is not even associated: the track stays where it was.
  tr.next_frame();
  tr.add_detections({car(5.3, 25, 0.29)});
  EXPECT_EQ(tr.tracks()[0].hits, 1);
  EXPECT_NE(test::error_of([&] { tr.add_detections({car(0, std::nan(""), 0.9)}); }).find("detection 0"), std::string::npos);
  Object no_score = car(1, 10);
  no_score.score.reset();
  EXPECT_NE(test::error_of([&] { tr.add_detections({no_score}); }).find("no score"), std::string::npos);
}

TEST(Tracker, ATrackEndsWhenItsBoxLeavesTheView) {
  Tracker t2({}, kitti_p2(), 1242, 375);
  t2.next_frame();
  t2.add_detections({car(0, 6)});
  // Learn a speed of -10 m/s in z, then coast: the car passes behind the camera within a second.
  for (int f = 1; f <= 4; ++f) {
    t2.next_frame();
    t2.add_detections({car(0, 6 - 1.0 * f)});
  }
  ASSERT_EQ(t2.tracks().size(), 1u);
  for (int f = 5; f <= 12 && !t2.tracks().empty(); ++f) t2.next_frame();
  EXPECT_TRUE(t2.tracks().empty());
}

TEST(Tracker, VernierMeasurementsFollowATrackAndAFailureAsksForTheDetector) {
  TrackerOptions opt;
  opt.refiner = opt.detector;  // V trusted in depth as much as M, so that it alone can carry the track's motion
  Tracker tr(opt, kitti_p2(), 1242, 375);
  tr.next_frame();
  tr.add_detections({car(1, 20)});
  std::vector<int> ids;
  for (int f = 1; f <= 6; ++f) {
    tr.next_frame();
    const auto props = tr.predicted_boxes(&ids);
    ASSERT_EQ(props.size(), 1u);
    // The car really moves at 1 m per frame away from the camera; V reports it where it is.
    tr.add_refined(ids, {car(1, 20 + f)});
    EXPECT_FALSE(tr.wants_detector());
    ASSERT_EQ(tr.frame_output().size(), 1u);
    EXPECT_NEAR(tr.frame_output()[0].object.z, 20 + f, 0.35);
  }
  EXPECT_GT(tr.tracks()[0].kf.velocity().y(), 5);  // the filter learned the motion from V alone
  tr.next_frame();
  tr.predicted_boxes(&ids);
  tr.add_refined(ids, {std::nullopt});
  EXPECT_TRUE(tr.wants_detector());
  EXPECT_TRUE(tr.frame_output().empty());  // hidden until measured again
  tr.next_frame();
  tr.add_detections({car(1, 28)});
  ASSERT_EQ(tr.frame_output().size(), 1u);
  EXPECT_EQ(tr.frame_output()[0].track_id, ids[0]);
  EXPECT_NE(test::error_of([&] { tr.add_refined({99}, {car(0, 10)}); }).find("track 99"), std::string::npos);
  EXPECT_NE(test::error_of([&] { tr.add_refined({0, 1}, {car(0, 10)}); }).find("one result per track"), std::string::npos);
}

TEST(Tracker, VernierMovesATrackAcrossTheViewingRayMoreThanAlongIt) {
  // Default noise: V's depth sigma is 10x M's. A track born at (1, 20) and V's box 0.5 m right and 1 m farther on
  // the next frame: the filter takes most of the lateral shift (the ray tilts by 3 degrees) and little of the depth one; with V's depth
  // noise equal to M's it takes most of both.
  for (const bool weak_depth : {true, false}) {
    TrackerOptions opt;
    if (!weak_depth) opt.refiner = opt.detector;
    Tracker tr(opt, kitti_p2(), 1242, 375);
    tr.next_frame();
    tr.add_detections({car(1, 20)});
    tr.next_frame();
    std::vector<int> ids;
    tr.predicted_boxes(&ids);
    tr.add_refined(ids, {car(1.5, 21)});
    const Eigen::Vector2d p = tr.tracks()[0].kf.position();
    EXPECT_GT(p.x() - 1, 0.8 * 0.5) << weak_depth;
    if (weak_depth) EXPECT_LT(p.y() - 20, 0.1 * 1.0);
    else EXPECT_GT(p.y() - 20, 0.6 * 1.0);
  }
}

TEST(Tracker, OnlyUncertainTracksAreProposedAboveASigma) {
  TrackerOptions opt;
  opt.detector = {0.02, 0, 0.05, 0};
  Tracker tr(opt, kitti_p2(), 1242, 375);
  tr.next_frame();
  tr.add_detections({car(1, 20)});
  std::vector<int> ids;
  tr.next_frame();
  // Young: one position, no velocity yet (12 m/s a priori: 1.2 m after a frame).
  EXPECT_EQ(tr.predicted_boxes(&ids, 0.3).size(), 1u);
  for (int f = 1; f < 12; ++f) {
    tr.add_detections({car(1, 20 + 0.5 * f)});
    tr.next_frame();
  }
  // Measured to 5 cm for a second: its prediction is good to centimetres, V is not asked.
  EXPECT_TRUE(tr.predicted_boxes(&ids, 0.3).empty());
  EXPECT_TRUE(ids.empty());
  EXPECT_EQ(tr.predicted_boxes(&ids).size(), 1u);  // without a threshold, every confirmed track
  // Coasting, its uncertainty grows until V is asked again.
  int coast = 0;
  while (tr.predicted_boxes(&ids, 0.3).empty() && coast < 100) tr.next_frame(), ++coast;
  EXPECT_GT(coast, 2);
  EXPECT_LT(coast, 20);  // max_coast_s (2 s) would end it at 20
}

// The bundled sequence (20 frames, 9 tracks, cars passing and occluding each other) with its ground truth as the
// detector on key frames and, with `vernier`, as V on the others (V returns the ground-truth car nearest to the
// proposal, within 3 m, else fails); scored by the TrackEval port with 3D IoU.
snvc::eval::TrackingResult track_ground_truth(int key_every, bool vernier) {
  const auto gt = snvc::kitti::read_tracking_file(kSeq + "/label_02/0000.txt");
  const auto calib = snvc::kitti::read_calib_file(kSeq + "/calib/0000.txt");
  std::map<int, std::vector<Object>> by_frame;
  int frames = 0;
  for (const auto& r : gt) {
    frames = std::max(frames, r.frame + 1);
    if (r.object.type != "Car") continue;
    Object o = r.object;
    o.score = 0.9;
    by_frame[r.frame].push_back(o);
  }
  // Exact detections: the tracker is told so (the defaults model M's metre-scale depth error at 40 m, and a
  // filter that expects that much noise lags behind exact boxes).
  TrackerOptions opt;
  opt.detector = opt.refiner = {0.02, 0, 0.05, 0};
  Tracker tr(opt, calib.P[2], 1242, 375);
  std::vector<snvc::kitti::TrackedObject> rows;
  for (int f = 0; f < frames; ++f) {
    tr.next_frame();
    if (f % key_every == 0) {
      tr.add_detections(by_frame[f]);
    } else if (vernier) {
      std::vector<int> ids;
      std::vector<std::optional<Object>> found;
      for (const Object& p : tr.predicted_boxes(&ids)) {
        std::optional<Object> best;
        for (const Object& o : by_frame[f])
          if (std::hypot(o.x - p.x, o.z - p.z) < (best ? std::hypot(best->x - p.x, best->z - p.z) : 3.0)) best = o;
        found.push_back(best);
      }
      tr.add_refined(ids, found);
    }
    for (auto& r : tr.frame_output()) rows.push_back(r);
  }
  snvc::eval::TrackingSequence seq;
  seq.name = "0000", seq.frames = frames, seq.gt = gt, seq.tracker = rows;
  return snvc::eval::evaluate_tracking({seq}, snvc::eval::TrackSimilarity::kBox3d);
}

TEST(Tracker, GroundTruthDetectionsOnEveryFrameGiveEveryIdentity) {
  const auto r = track_ground_truth(1, false);
  EXPECT_EQ(r.idsw, 0);
  EXPECT_GT(r.hota, 0.9) << "HOTA " << r.hota << " MOTA " << r.mota;
  EXPECT_GT(r.mota, 0.9);
  EXPECT_GT(r.idf1, 0.95);
}

TEST(Tracker, VernierBetweenKeyFramesKeepsWhatMotionAloneLoses) {
  const auto every = track_ground_truth(1, false), motion = track_ground_truth(5, false),
             vernier = track_ground_truth(5, true);
  SCOPED_TRACE("HOTA every frame " + std::to_string(every.hota) + ", every 5th + motion " +
               std::to_string(motion.hota) + ", every 5th + V " + std::to_string(vernier.hota));
  // Every fifth frame alone: new tracks have no velocity yet, and two cars passing each other in opposite
  // directions within 0.5 s swap identities; V measuring every track on every frame keeps them.
  EXPECT_LT(motion.hota, every.hota - 0.1);
  EXPECT_GT(motion.idsw, 0);
  EXPECT_EQ(vernier.idsw, 0);
  EXPECT_GT(vernier.hota, 0.85);
  EXPECT_GT(vernier.mota, motion.mota + 0.2);
}

}  // namespace
