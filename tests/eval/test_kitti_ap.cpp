// KITTI AP on hand-built sets whose curves are worked out on paper (in the comments), and the engine's
// evaluate() against a naive step-by-step restatement of the devkit (devkit_reference.cpp) on random sets.
//
// Paper rules used below (the devkit's): valid ground truth n; the true positives' scores sorted high to low
// give the score thresholds (recall_thresholds); sample t of the 41-point curve is the precision at the t-th
// threshold, interpolated as the maximum over samples t..40, and 0 where there is no threshold.
// R11 = (samples 0, 4, ..., 40) / 11, R40 = (samples 1..40) / 40, in percent.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "eval/devkit_reference.hpp"
#include "common/seed.hpp"
#include "snvc/error.hpp"
#include "snvc/eval/kitti_eval.hpp"

using namespace snvc::eval;
using snvc::kitti::Object;

namespace {

// An easy ground truth car (2D height 100 px, not truncated or occluded) at slot i: 2D boxes side by side,
// 3D boxes 10 m apart, so nothing overlaps anything of another slot.
Object gt_car(int i, const std::string& type = "Car") {
  Object o;
  o.type = type;
  o.truncated = 0;
  o.occluded = 0;
  o.alpha = 0.3;
  o.box2d = {10.0 + 120 * (i % 10), 100.0 + 150 * (i / 10), 110.0 + 120 * (i % 10), 200.0 + 150 * (i / 10)};
  o.h = 1.5, o.w = 1.6, o.l = 3.9;
  o.x = 10.0 * (i % 10), o.y = 1.6, o.z = 10.0 + 10.0 * (i / 10);
  o.ry = 0.1;
  return o;
}

// A detection identical to `g` with a score.
Object det_of(const Object& g, double score, const std::string& type = "") {
  Object d = g;
  d.type = type.empty() ? g.type : type;
  d.truncated = 0, d.occluded = 0;
  d.score = score;
  return d;
}

// A false positive far from everything (2D height 100 px, valid 3D box).
Object far_fp(double score, const std::string& type = "Car") {
  Object d = gt_car(0, type);
  d.box2d = {2000, 1000, 2100, 1100};
  d.x = -500, d.z = 500;
  d.score = score;
  return d;
}

const CurveResult& curve(const EvalResult& r, int metric, int diff, int cls = 0) {
  return r.classes.at(cls).curves[metric][diff];
}

constexpr double kOneSample = 100.0 / 11;  // R11 of a curve that is 1 at sample 0 only

}  // namespace

TEST(RecallThresholds, PaperCases) {
  // n = 1, one true positive: i = 0 is the last score, always taken -> 1 threshold.
  EXPECT_EQ(recall_thresholds({0.5}, 1).size(), 1u);
  // n = 40, 40 true positives: at i, current = i/40, l = (i+1)/40, r = (i+2)/40; r - current = 2/40 is never
  // below current - l = -1/40, so every score is taken -> 40 thresholds (samples 0..39; sample 40 stays 0).
  std::vector<double> s40;
  for (int i = 0; i < 40; ++i) s40.push_back(1.0 - i * 0.01);
  EXPECT_EQ(recall_thresholds(s40, 40).size(), 40u);
  // n = 80, 80 true positives: taken at i = 0, 1, then every odd i (at even i >= 2, r equals the current
  // sample position so r - current = 0 < current - l = 1/80 skips it) -> 1 + 40 = 41 thresholds.
  std::vector<double> s80;
  for (int i = 0; i < 80; ++i) s80.push_back(1.0 - i * 0.01);
  const auto t80 = recall_thresholds(s80, 80);
  ASSERT_EQ(t80.size(), 41u);
  EXPECT_EQ(t80[0], s80[0]);
  EXPECT_EQ(t80[1], s80[1]);
  EXPECT_EQ(t80[2], s80[3]);
  EXPECT_EQ(t80[40], s80[79]);
  // Scores in any order are sorted first; no true positives -> no thresholds.
  EXPECT_EQ(recall_thresholds({0.2, 0.9, 0.5}, 3), (std::vector<double>{0.9, 0.5, 0.2}));
  EXPECT_TRUE(recall_thresholds({}, 5).empty());
}

TEST(ApConventions, R11AndR40) {
  Curve ones;
  ones.fill(1.0);
  EXPECT_DOUBLE_EQ(ap_r11(ones), 100.0);
  EXPECT_DOUBLE_EQ(ap_r40(ones), 100.0);
  Curve first{};  // 1 at recall 0 only: R11 counts it (1/11), R40 skips recall 0
  first[0] = 1;
  EXPECT_DOUBLE_EQ(ap_r11(first), kOneSample);
  EXPECT_EQ(ap_r40(first), 0.0);
  Curve odd{};  // 1 at samples 1, 2, 3 only: R11 (0, 4, 8, ...) sees none, R40 sees 3 of 40
  odd[1] = odd[2] = odd[3] = 1;
  EXPECT_EQ(ap_r11(odd), 0.0);
  EXPECT_DOUBLE_EQ(ap_r40(odd), 7.5);
}

TEST(KittiAp, PerfectDetectionsGive100) {
  // 80 easy cars, each detected exactly: 41 thresholds (see RecallThresholds), precision 1 everywhere ->
  // 100 for every metric, both conventions and all difficulties (easy ground truth counts in all three);
  // identical alpha -> orientation similarity 1 -> AOS 100.
  Frame f{"0", {}, {}};
  for (int i = 0; i < 80; ++i) {
    f.gt.push_back(gt_car(i));
    f.det.push_back(det_of(f.gt.back(), 0.2 + 0.01 * i));
  }
  const auto r = evaluate({f}, {"Car"});
  ASSERT_EQ(r.classes.size(), 1u);
  for (int m = 0; m < kNumMetrics; ++m) {
    ASSERT_TRUE(r.classes[0].evaluated[m]);
    for (int d = 0; d < kNumDifficulties; ++d) {
      EXPECT_EQ(curve(r, m, d).n_gt, 80);
      EXPECT_EQ(curve(r, m, d).n_thresholds, 41);
      EXPECT_DOUBLE_EQ(ap_r11(curve(r, m, d).precision), 100.0) << m << " " << d;
      EXPECT_DOUBLE_EQ(ap_r40(curve(r, m, d).precision), 100.0) << m << " " << d;
    }
  }
  ASSERT_TRUE(r.classes[0].aos_evaluated);
  EXPECT_DOUBLE_EQ(ap_r11(curve(r, 0, 1).aos), 100.0);
  EXPECT_DOUBLE_EQ(ap_r40(curve(r, 0, 1).aos), 100.0);
}

TEST(KittiAp, FewGroundTruthShowTheR11R40Difference) {
  // One car detected exactly: one threshold -> the curve is 1 at sample 0 only: R11 = 100/11, R40 = 0.
  Frame one{"0", {gt_car(0)}, {}};
  one.det.push_back(det_of(one.gt[0], 0.9));
  auto r = evaluate({one}, {"Car"});
  for (int m = 0; m < kNumMetrics; ++m) {
    EXPECT_DOUBLE_EQ(ap_r11(curve(r, m, 0).precision), kOneSample);
    EXPECT_EQ(ap_r40(curve(r, m, 0).precision), 0.0);
  }
  // 40 cars detected exactly: 40 thresholds (samples 0..39 = 1, sample 40 = 0):
  // R11 = 10/11 (samples 0, 4, ..., 36) = 90.909..., R40 = 39/40 = 97.5.
  Frame forty{"0", {}, {}};
  for (int i = 0; i < 40; ++i) {
    forty.gt.push_back(gt_car(i));
    forty.det.push_back(det_of(forty.gt.back(), 0.5 + 0.01 * i));
  }
  r = evaluate({forty}, {"Car"});
  EXPECT_DOUBLE_EQ(ap_r11(curve(r, 2, 1).precision), 1000.0 / 11);
  EXPECT_DOUBLE_EQ(ap_r40(curve(r, 2, 1).precision), 97.5);
}

TEST(KittiAp, OneFalsePositiveAtTheTopScore) {
  // 80 cars detected exactly with scores below 0.99, plus one false positive at 0.99. Threshold t keeps the
  // false positive and n_t true positives (n_0 = 1, n_t = 2t), precision n_t / (n_t + 1) grows with t, so the
  // interpolated curve is the last value everywhere: 80/81 -> R11 = R40 = 8000/81 = 98.7654...
  Frame f{"0", {}, {}};
  for (int i = 0; i < 80; ++i) {
    f.gt.push_back(gt_car(i));
    f.det.push_back(det_of(f.gt.back(), 0.1 + 0.01 * i));
  }
  f.det.push_back(far_fp(0.99));
  const auto r = evaluate({f}, {"Car"});
  for (int m = 0; m < kNumMetrics; ++m) {
    EXPECT_DOUBLE_EQ(ap_r11(curve(r, m, 0).precision), 8000.0 / 81) << m;
    EXPECT_DOUBLE_EQ(ap_r40(curve(r, m, 0).precision), 8000.0 / 81) << m;
  }
  // AOS: the false positive has similarity 0, the true positives 1 -> the same 80/81.
  EXPECT_DOUBLE_EQ(ap_r40(curve(r, 0, 0).aos), 8000.0 / 81);
}

TEST(KittiAp, OverlapExactlyAtTheThresholdIsNoMatch) {
  // 2D: ground truth [10,110] x [100,200], detection [10,80] x [100,200]: IoU = 7000 / 10000 = 0.7 exactly,
  // and a match needs > 0.7 -> no true positive, no threshold -> AP 0. One pixel wider (IoU 0.71) -> 100/11.
  Frame f{"0", {gt_car(0)}, {}};
  Object d = det_of(f.gt[0], 0.8);
  d.box2d[2] = 80;
  f.det.push_back(d);
  auto r = evaluate({f}, {"Car"});
  EXPECT_EQ(curve(r, 0, 0).n_thresholds, 0);
  EXPECT_EQ(ap_r11(curve(r, 0, 0).precision), 0.0);
  f.det[0].box2d[2] = 81;
  r = evaluate({f}, {"Car"});
  EXPECT_DOUBLE_EQ(ap_r11(curve(r, 0, 0).precision), kOneSample);

  // The same rule in the precision pass: car A detected exactly (score 0.5) gives the only threshold; car B's
  // detection (score 0.9) has IoU exactly 0.7 -> a false positive (and B a false negative): precision 1/2 ->
  // R11 = 50/11 (it would be 100/11 if IoU 0.7 matched).
  Frame two{"0", {gt_car(0), gt_car(1)}, {}};
  two.det = {det_of(two.gt[0], 0.5), det_of(two.gt[1], 0.9)};
  two.det[1].box2d[2] = two.det[1].box2d[0] + 70;
  r = evaluate({two}, {"Car"});
  EXPECT_EQ(curve(r, 0, 0).n_thresholds, 1);
  EXPECT_DOUBLE_EQ(ap_r11(curve(r, 0, 0).precision), kOneSample / 2);

  // BEV / 3D for a Pedestrian (overlap > 0.5): ground truth footprint 1 x 1 m, detection 0.5 m long inside
  // it, same height 2 m: BEV IoU = 0.5 / 1 and 3D IoU = 1 / (2 + 1 - 1) = 0.5, exactly (binary fractions) ->
  // no match; 0.52 m long -> IoU 0.52 -> a match.
  Object g = gt_car(0, "Pedestrian");
  g.x = 0, g.z = 10, g.l = 1, g.w = 1, g.h = 2, g.ry = 0;
  Frame p{"0", {g}, {det_of(g, 0.7)}};
  p.det[0].l = 0.5;
  r = evaluate({p}, {"Pedestrian"});
  EXPECT_DOUBLE_EQ(ap_r11(curve(r, 0, 0).precision), kOneSample);  // 2D boxes identical
  EXPECT_EQ(ap_r11(curve(r, 1, 0).precision), 0.0);
  EXPECT_EQ(ap_r11(curve(r, 2, 0).precision), 0.0);
  p.det[0].l = 0.52;
  r = evaluate({p}, {"Pedestrian"});
  EXPECT_DOUBLE_EQ(ap_r11(curve(r, 1, 0).precision), kOneSample);
  EXPECT_DOUBLE_EQ(ap_r11(curve(r, 2, 0).precision), kOneSample);
}

TEST(KittiAp, EqualScoresGoToTheFirstDetection) {
  // 2D boxes (x ranges, all 100 px tall): car 1 [100, 200], car 2 [130, 230]; detection a = car 1 exactly,
  // detection b [115, 215] overlaps both cars by 85/115 = 0.74; a overlaps car 2 by 7000/13000 = 0.54 only.
  // Both scores are 0.9. Threshold pass, det order (a, b): car 1 takes the first highest-scoring candidate,
  // a; car 2 takes b -> two true positive scores -> thresholds at samples 0 and 1 (n = 2) -> with precision 1
  // (the precision pass pairs car 1 with its best overlap, a, and car 2 with b): R11 = 100/11, R40 = 1/40.
  // Order (b, a): car 1 takes b, car 2 has no candidate left -> one threshold -> R40 = 0.
  Frame f{"0", {gt_car(0), gt_car(0)}, {}};
  f.gt[0].box2d = {100, 100, 200, 200};
  f.gt[1].box2d = {130, 100, 230, 200};
  Object a = det_of(f.gt[0], 0.9), b = det_of(f.gt[0], 0.9);
  b.box2d = {115, 100, 215, 200};
  f.det = {a, b};
  auto r = evaluate({f}, {"Car"});
  EXPECT_EQ(curve(r, 0, 0).n_thresholds, 2);
  EXPECT_DOUBLE_EQ(ap_r11(curve(r, 0, 0).precision), kOneSample);
  EXPECT_DOUBLE_EQ(ap_r40(curve(r, 0, 0).precision), 2.5);
  f.det = {b, a};
  r = evaluate({f}, {"Car"});
  EXPECT_EQ(curve(r, 0, 0).n_thresholds, 1);
  EXPECT_DOUBLE_EQ(ap_r11(curve(r, 0, 0).precision), kOneSample);
  EXPECT_EQ(ap_r40(curve(r, 0, 0).precision), 0.0);
}

TEST(KittiAp, DetectionInDontCareAreaIsNoFalsePositive) {
  // One car detected exactly (score 0.5) and a second detection (score 0.9) lying inside a DontCare area.
  // 2D: the detection is covered by the area (intersection / its own area = 1 > 0.7) -> not a false positive,
  // precision 1 at the single threshold -> R11 = 100/11. Without the DontCare area it is a false positive at
  // the top score: precision 1/2 -> R11 = 50/11. BEV / 3D: DontCare areas have x = y = z = -1000 and size
  // -1, so (as in the devkit) they cover nothing there -> 50/11 either way.
  Object dc;
  dc.type = "DontCare";
  dc.truncated = -1, dc.occluded = -1, dc.alpha = -10;
  dc.box2d = {1500, 50, 1700, 400};
  dc.h = dc.w = dc.l = -1, dc.x = dc.y = dc.z = -1000, dc.ry = -10;
  Object in_dc = far_fp(0.9);
  in_dc.box2d = {1550, 100, 1650, 250};
  Frame f{"0", {gt_car(0), dc}, {}};
  f.det = {det_of(f.gt[0], 0.5), in_dc};
  auto r = evaluate({f}, {"Car"});
  EXPECT_DOUBLE_EQ(ap_r11(curve(r, 0, 0).precision), kOneSample);
  EXPECT_DOUBLE_EQ(ap_r11(curve(r, 1, 0).precision), kOneSample / 2);
  EXPECT_DOUBLE_EQ(ap_r11(curve(r, 2, 0).precision), kOneSample / 2);
  // Only 60 % inside the area (0.6 <= 0.7): a false positive again.
  f.det[1].box2d = {1640, 100, 1740, 250};
  r = evaluate({f}, {"Car"});
  EXPECT_DOUBLE_EQ(ap_r11(curve(r, 0, 0).precision), kOneSample / 2);
  f.gt.pop_back();
  f.det[1] = in_dc;
  r = evaluate({f}, {"Car"});
  EXPECT_DOUBLE_EQ(ap_r11(curve(r, 0, 0).precision), kOneSample / 2);
}

TEST(KittiAp, NeighbouringClasses) {
  // A Car detection (score 0.9) on a Van: Van ground truth is ignored for Car, so the detection is absorbed
  // (neither TP nor FP); with the car detected at 0.5 the precision is 1 -> 100/11. On a Truck (not a
  // neighbour) the detection is a false positive at the top score -> 50/11.
  Frame f{"0", {gt_car(0), gt_car(1, "Van")}, {}};
  f.det = {det_of(f.gt[0], 0.5), det_of(f.gt[1], 0.9, "Car")};
  auto r = evaluate({f}, {"Car"});
  for (int m = 0; m < kNumMetrics; ++m) {
    EXPECT_EQ(curve(r, m, 0).n_gt, 1);
    EXPECT_DOUBLE_EQ(ap_r11(curve(r, m, 0).precision), kOneSample) << m;
  }
  f.gt[1].type = "Truck";
  r = evaluate({f}, {"Car"});
  EXPECT_DOUBLE_EQ(ap_r11(curve(r, 0, 0).precision), kOneSample / 2);
  // A detection labelled Van on the car is not a Car detection: the car is missed -> AP 0.
  f.gt[1].type = "Van";
  f.det = {det_of(f.gt[0], 0.9, "Van"), far_fp(0.1)};
  r = evaluate({f}, {"Car"});
  EXPECT_EQ(curve(r, 0, 0).n_thresholds, 0);
  EXPECT_EQ(ap_r11(curve(r, 0, 0).precision), 0.0);
  // Person_sitting for Pedestrian: same absorption.
  Frame p{"0", {gt_car(0, "Pedestrian"), gt_car(1, "Person_sitting")}, {}};
  p.det = {det_of(p.gt[0], 0.5), det_of(p.gt[1], 0.9, "Pedestrian")};
  r = evaluate({p}, {"Pedestrian"});
  EXPECT_DOUBLE_EQ(ap_r11(curve(r, 0, 0).precision), kOneSample);
  // ...but Person_sitting is no neighbour of Cyclist: a Cyclist detection on it is a false positive.
  p.gt[0].type = "Cyclist";
  p.det = {det_of(p.gt[0], 0.5), det_of(p.gt[1], 0.9, "Cyclist")};
  r = evaluate({p}, {"Cyclist"});
  EXPECT_DOUBLE_EQ(ap_r11(curve(r, 0, 0).precision), kOneSample / 2);
}

TEST(KittiAp, Difficulties) {
  // Ground truth counts for a difficulty when height > 40 / 25 / 25 px, occlusion <= 0 / 1 / 2 and
  // truncation <= 0.15 / 0.3 / 0.5. Each car here is detected exactly, so each difficulty's n_gt is the
  // number of cars that count for it.
  std::vector<Object> g;
  g.push_back(gt_car(0));  // easy, moderate, hard
  g.push_back(gt_car(1));
  g.back().box2d[3] = g.back().box2d[1] + 40;  // exactly 40 px: not easy (the devkit ignores height <= 40)
  g.push_back(gt_car(2));
  g.back().box2d[3] = g.back().box2d[1] + 25;  // exactly 25 px: in no difficulty
  g.push_back(gt_car(3));
  g.back().occluded = 1;  // moderate, hard
  g.push_back(gt_car(4));
  g.back().occluded = 3;  // none (unknown occlusion)
  g.push_back(gt_car(5));
  g.back().truncated = 0.3;  // moderate, hard
  g.push_back(gt_car(6));
  g.back().truncated = 0.31;  // hard
  g.push_back(gt_car(7));
  g.back().truncated = 0.51;  // none
  Frame f{"0", g, {}};
  for (size_t i = 0; i < g.size(); ++i) f.det.push_back(det_of(g[i], 0.9 - 0.01 * i));
  const auto r = evaluate({f}, {"Car"});
  EXPECT_EQ(curve(r, 0, 0).n_gt, 1);
  EXPECT_EQ(curve(r, 0, 1).n_gt, 4);  // 0, 1 (40 px), 3, 5
  EXPECT_EQ(curve(r, 0, 2).n_gt, 5);  // + 6
  // Detections of ignored ground truth are absorbed, never false positives -> precision 1 wherever sampled.
  for (int d = 0; d < kNumDifficulties; ++d)
    for (int t = 0; t < curve(r, 0, d).n_thresholds; ++t) EXPECT_EQ(curve(r, 0, d).precision[t], 1.0);
}

TEST(KittiAp, SmallDetectionsAreIgnored) {
  // A false positive (score 0.9) 39.99 px tall: the devkit truncates the height to the integer 39 < 40, so it
  // is ignored for easy (R11 = 100/11 with the car detected exactly) and counts for moderate (50/11).
  Frame f{"0", {gt_car(0)}, {}};
  Object small = far_fp(0.9);
  small.box2d = {2000, 1000, 2100, 1039.99};
  f.det = {det_of(f.gt[0], 0.5), small};
  auto r = evaluate({f}, {"Car"});
  EXPECT_DOUBLE_EQ(ap_r11(curve(r, 0, 0).precision), kOneSample);
  EXPECT_DOUBLE_EQ(ap_r11(curve(r, 0, 1).precision), kOneSample / 2);
  // The devkit ignores small detections (ignored_det = 1) whatever their class, yet still matches them to
  // ground truth. A moderate car 30 px tall, detected exactly at score 0.5, and a Pedestrian detection 24.5
  // px tall (truncated to 24 < 25) at score 0.95 on it (IoU 24.5 / 30 = 0.82 > 0.7): in the threshold pass
  // the highest-scoring candidate wins, the pedestrian, which absorbs the car -> no true positive, no
  // threshold, moderate AP 0. Without the pedestrian detection: 100/11.
  Frame m{"0", {gt_car(0)}, {}};
  m.gt[0].box2d = {10, 100, 110, 130};
  Object ped = det_of(m.gt[0], 0.95, "Pedestrian");
  ped.box2d[3] = 124.5;
  m.det = {det_of(m.gt[0], 0.5), ped};
  r = evaluate({m}, {"Car"});
  EXPECT_EQ(curve(r, 0, 0).n_gt, 0);  // 30 px: not easy
  EXPECT_EQ(curve(r, 0, 1).n_gt, 1);
  EXPECT_EQ(curve(r, 0, 1).n_thresholds, 0);
  EXPECT_EQ(ap_r11(curve(r, 0, 1).precision), 0.0);
  m.det.pop_back();
  r = evaluate({m}, {"Car"});
  EXPECT_DOUBLE_EQ(ap_r11(curve(r, 0, 1).precision), kOneSample);
}

TEST(KittiAp, AosFromAlpha) {
  // 80 exact cars whose detections have alpha off by pi/2: similarity (1 + cos(pi/2)) / 2 = 1/2 for every
  // true positive -> AOS 50 in both conventions while AP stays 100.
  Frame f{"0", {}, {}};
  for (int i = 0; i < 80; ++i) {
    f.gt.push_back(gt_car(i));
    f.det.push_back(det_of(f.gt.back(), 0.2 + 0.01 * i));
    f.det.back().alpha += M_PI / 2;
  }
  auto r = evaluate({f}, {"Car"});
  EXPECT_DOUBLE_EQ(ap_r11(curve(r, 0, 0).precision), 100.0);
  EXPECT_NEAR(ap_r11(curve(r, 0, 0).aos), 50.0, 1e-9);
  EXPECT_NEAR(ap_r40(curve(r, 0, 0).aos), 50.0, 1e-9);
  // One detection with alpha = -10 (no orientation) anywhere switches AOS off, as in the devkit.
  f.det.push_back(far_fp(0.01, "Pedestrian"));
  f.det.back().alpha = -10;
  r = evaluate({f}, {"Car"});
  EXPECT_FALSE(r.aos_valid);
  EXPECT_FALSE(r.classes[0].aos_evaluated);
}

TEST(KittiAp, WhichMetricsAreEvaluated) {
  // The devkit evaluates a class only when it has detections, and BEV / 3D only when some detection carries
  // that data. A 2D-only detector writes x = y = z = -1000.
  Frame f{"0", {gt_car(0), gt_car(1, "Pedestrian")}, {}};
  Object d2 = det_of(f.gt[0], 0.9);
  d2.x = d2.y = d2.z = -1000;
  f.det = {d2};
  const auto r = evaluate({f}, {"Car", "Pedestrian", "Cyclist"});
  ASSERT_EQ(r.classes.size(), 3u);
  EXPECT_TRUE(r.classes[0].evaluated[0]);
  EXPECT_FALSE(r.classes[0].evaluated[1]);
  EXPECT_FALSE(r.classes[0].evaluated[2]);
  for (int c = 1; c < 3; ++c)
    for (int m = 0; m < kNumMetrics; ++m) EXPECT_FALSE(r.classes[c].evaluated[m]);
  // Height h = 0 but x, z and w, l valid: BEV yes, 3D no.
  f.det[0] = det_of(f.gt[0], 0.9);
  f.det[0].h = 0;
  const auto r2 = evaluate({f}, {"Car"});
  EXPECT_TRUE(r2.classes[0].evaluated[1]);
  EXPECT_FALSE(r2.classes[0].evaluated[2]);
  EXPECT_THROW(evaluate({f}, {"Truck"}), snvc::Error);
}

TEST(KittiAp, MatchesNaiveDevkitRestatementOnRandomSets) {
  // Random frames with every ingredient: all classes and neighbours, DontCare areas, small / truncated /
  // occluded objects, class confusions, detections in DontCare areas, duplicates, tied scores, 2-decimal
  // rounding. The engine's curves must equal the naive restatement bitwise.
  const unsigned seed = test::fresh_seed();
  SCOPED_TRACE("seed " + std::to_string(seed) + " (rerun with SNVC_TEST_SEED)");
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  auto r2 = [](double v) { return std::round(v * 100) / 100; };
  const char* types[] = {"Car",    "Car", "Car", "Van", "Truck", "Pedestrian", "Pedestrian", "Person_sitting",
                         "Cyclist"};
  std::vector<Frame> frames(150);
  for (size_t fi = 0; fi < frames.size(); ++fi) {
    Frame& f = frames[fi];
    f.id = std::to_string(fi);
    const int n = static_cast<int>(u(rng) * 9);
    for (int i = 0; i < n; ++i) {
      Object g;
      g.type = types[static_cast<int>(u(rng) * 9)];
      g.truncated = r2(u(rng) < 0.7 ? 0 : u(rng) * 0.7);
      g.occluded = static_cast<int>(u(rng) * 4);
      g.alpha = r2((u(rng) * 2 - 1) * M_PI);
      const double x1 = r2(u(rng) * 1100), y1 = r2(100 + u(rng) * 150), hh = r2(15 + u(rng) * 120);
      g.box2d = {x1, y1, r2(x1 + hh * (0.5 + u(rng))), r2(y1 + hh)};
      g.h = r2(1.4 + u(rng) * 0.4), g.w = r2(0.6 + u(rng) * 1.2), g.l = r2(0.8 + u(rng) * 3.5);
      g.x = r2(-15 + u(rng) * 30), g.y = r2(1.5 + u(rng) * 0.3), g.z = r2(5 + u(rng) * 40);
      g.ry = r2((u(rng) * 2 - 1) * M_PI);
      f.gt.push_back(g);
    }
    if (u(rng) < 0.5) {
      Object dc;
      dc.type = "DontCare";
      dc.truncated = -1, dc.occluded = -1, dc.alpha = -10;
      const double x1 = r2(u(rng) * 1100), y1 = r2(100 + u(rng) * 150);
      dc.box2d = {x1, y1, r2(x1 + 20 + u(rng) * 150), r2(y1 + 20 + u(rng) * 100)};
      dc.h = dc.w = dc.l = -1, dc.x = dc.y = dc.z = -1000, dc.ry = -10;
      f.gt.insert(f.gt.begin() + static_cast<long>(u(rng) * f.gt.size()), dc);
    }
    for (const auto& g : f.gt) {
      const int copies = u(rng) < 0.15 ? 2 : (u(rng) < 0.8 ? 1 : 0);  // duplicates and misses
      for (int k = 0; k < copies; ++k) {
        Object d = g;
        d.truncated = 0, d.occluded = 0;
        if (g.type == "DontCare" || u(rng) < 0.1) d.type = types[static_cast<int>(u(rng) * 9)];
        if (g.type == "DontCare")
          d.h = 1.5, d.w = 1.6, d.l = 3.9, d.x = 0, d.y = 1.6, d.z = 20, d.ry = 0, d.alpha = 0;
        const double s = u(rng) * 0.15;
        for (int c = 0; c < 4; ++c) d.box2d[c] = r2(d.box2d[c] + (u(rng) - 0.5) * 20 * s);
        d.x = r2(d.x + (u(rng) - 0.5) * 2 * s), d.z = r2(d.z + (u(rng) - 0.5) * 3 * s);
        d.y = r2(d.y + (u(rng) - 0.5) * s), d.ry = r2(d.ry + (u(rng) - 0.5) * s);
        d.l = r2(d.l * (1 + (u(rng) - 0.5) * s)), d.alpha = r2(d.alpha + (u(rng) - 0.5));
        d.score = std::round(u(rng) * 20) / 20;  // many ties
        f.det.push_back(d);
      }
    }
    for (int k = static_cast<int>(u(rng) * 4); k > 0; --k) {  // random false positives
      Object d = far_fp(std::round(u(rng) * 20) / 20, types[static_cast<int>(u(rng) * 9)]);
      d.box2d = {r2(u(rng) * 1100), 150, 0, r2(150 + 10 + u(rng) * 80)};
      d.box2d[2] = r2(d.box2d[0] + 30 + u(rng) * 100);
      d.x = r2(-15 + u(rng) * 30), d.z = r2(5 + u(rng) * 40);
      f.det.push_back(d);
    }
    std::shuffle(f.det.begin(), f.det.end(), rng);
  }
  const std::vector<std::string> classes = {"Car", "Pedestrian", "Cyclist"};
  const auto r = evaluate(frames, classes);
  ASSERT_TRUE(r.aos_valid);
  int nonzero = 0;
  for (size_t c = 0; c < classes.size(); ++c) {
    const ClassSpec spec = class_spec(classes[c]);
    for (int m = 0; m < kNumMetrics; ++m) {
      ASSERT_TRUE(r.classes[c].evaluated[m]);
      for (int d = 0; d < kNumDifficulties; ++d) {
        const auto ref =
            snvc::eval::testing::reference_curve(frames, spec, static_cast<Metric>(m), d, m == 0);
        const auto& got = r.classes[c].curves[m][d];
        EXPECT_EQ(got.n_gt, ref.n_gt);
        for (int t = 0; t < kSamplePoints; ++t) {
          EXPECT_EQ(got.precision[t], ref.precision[t])
              << classes[c] << " metric " << m << " diff " << d << " t " << t;
          if (m == 0) {
            EXPECT_EQ(got.aos[t], ref.aos[t]) << classes[c] << " diff " << d << " t " << t;
          }
        }
        if (ap_r40(got.precision) > 0) ++nonzero;
      }
    }
  }
  EXPECT_GT(nonzero, 20);  // the random sets produce real curves, not empty ones
}
