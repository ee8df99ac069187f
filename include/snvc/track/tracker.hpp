// Tracking-by-detection of cars in one stereo sequence (docs/tracking.md): each track is a constant-velocity
// Kalman filter of its footprint centre in the camera's ground plane (ground_kalman.hpp) with its box's size,
// height and heading; measurements come from a detector (M on key frames, associated to the tracks by the
// Hungarian assignment on gated centre distances) and from the Vernier network V (each live track's predicted box
// is V's proposal, so V's box is that track's measurement, no association). Host only: the caller runs the networks.
//
// Per frame: next_frame(); then add_detections() and / or add_refined() (the boxes of predicted_boxes()); then
// frame_output(). Frame 0 needs detections (nothing is tracked before).
// Camera-frame motion includes the ego car's: a parked car approaches at the ego speed. A new track's velocity
// prior is therefore the median velocity of the tracks measured at least twice (the scene's usual motion), zero
// while there are none.
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "snvc/geometry/roi.hpp"
#include "snvc/kitti/label.hpp"
#include "snvc/kitti/tracking.hpp"
#include "snvc/track/ground_kalman.hpp"

namespace snvc::track {

// Position noise of a measurement source, as a function of the distance d (metres) from the camera: standard
// deviations sigma_across = across0 + across1 d across the viewing ray and sigma_along = along0 + along2 d^2 along
// it (stereo depth error grows with d^2). Defaults: fitted to the shipped M's residuals on 1,109 matched
// synthetic boxes (docs/vernier_error_budget.md, "M's error": sigma 0.09 / 0.25 m below 10 m, 0.21 / 0.88 m at
// 20-30 m, 0.55 / 1.93 m at 30-40 m, lateral / depth).
struct PositionNoise {
  double across0 = 0.03, across1 = 0.01;
  double along0 = 0.15, along2 = 0.0015;
  Eigen::Matrix2d covariance(const Eigen::Vector2d& pos) const;
};

struct TrackerOptions {
  double frame_interval_s = 0.1;  // KITTI's 10 Hz
  MotionNoise motion;
  PositionNoise detector;  // M's boxes
  // V's boxes: M's noise across the viewing ray, 10x M's along it. V-A barely corrects depth and each of its boxes is
  // the next frame's proposal, so at M's depth noise its bias accumulated (mean depth error -0.43 m one frame after
  // a key frame, -1.81 m four frames after). 10: HOTA 34.89 against 32.46 at 1 on the tuning sequences
  // (docs/tracking.md).
  PositionNoise refiner{0.03, 0.01, 1.5, 0.015};
  // Detections below are ignored (M's weak boxes are metres off: docs/vernier_error_budget.md). 0.3: the best mean
  // HOTA of 0.05, 0.2, 0.3, 0.4 on the tuning sequences (docs/tracking.md), with the birth score 0.4.
  double min_score = 0.3;
  // An unmatched detection at least this good starts a track. 0.4: the best HOTA of 0.2-0.6 for the shipped M on
  // 4 tuning sequences x 50 frames (snvc-synth --seed 2; docs/tracking.md), every frame and every fifth with motion
  // only; with stereo and temporal alignment between key frames 0.35 (snvc track's default there).
  double birth_score = 0.4;
  double birth_clearance = 1.5;  // ... unless a live track's centre is this close (metres): a duplicate
  double gate_chi2 = 13.8;    // association gate: squared Mahalanobis distance (chi^2, 2 dof, 0.999), also the cost
  // ... and the centre distance at most gate_metres + gate_speed * (time since the track's last measurement): no car
  // moves faster than gate_speed relative to the camera (an oncoming car at 15 m/s seen from one at 14 m/s: 29).
  double gate_metres = 2.0, gate_speed = 30.0;
  int max_detector_misses = 2;  // key frames in a row without a matching detection before a track ends
  int max_refiner_misses = 2;   // V failures in a row (filtered, unseen, low confidence) before a track ends
  double max_coast_s = 2.0;     // the longest time a track lives without any measurement
  double size_smoothing = 0.3;  // weight of a new detection in the track's h, w, l and y
  double heading_smoothing = 0.5;  // weight of a new measurement's heading (after resolving the pi ambiguity)
};

struct Track {
  int id = 0;
  std::string type = "Car";
  GroundKalman kf;
  double y = 0, h = 0, w = 0, l = 0, ry = 0;  // KITTI box fields (y: bottom, camera frame)
  double score = 0;                           // the last matching detection's score
  int hits = 0;                               // measurements so far (detections and V)
  int detector_misses = 0;                    // consecutive detector attempts without a match
  int refiner_misses = 0;                     // consecutive V failures since the last measurement
  double since_measured_s = 0;                // time since the last measurement
  bool measured = false;                      // measured on the current frame
  kitti::Object box() const;                  // the current box (x, z from the filter)
};

class Tracker {
 public:
  // The view of the sequence's left image: P2 and the image size (a track whose box leaves it ends).
  Tracker(const TrackerOptions& options, const geometry::Mat34& P2, int width, int height);

  // Starts the next frame (the first call starts frame 0): ends the tracks that are done, predicts the others.
  void next_frame();
  int frame() const { return frame_; }

  // A detector's boxes on the current frame (type Car, score required): associate, update, start, miss.
  void add_detections(const std::vector<kitti::Object>& detections);
  // The proposals for V on the current frame: the predicted boxes of the tracks the detector last confirmed whose
  // predicted position is uncertain by at least `min_sigma` metres (the square root of the largest eigenvalue of
  // its covariance; 0: every such track); `ids` receives their track ids in the same order.
  std::vector<kitti::Object> predicted_boxes(std::vector<int>* ids, double min_sigma = 0) const;
  // V's results for those tracks: a box (x, z, ry used) or nullopt where V failed.
  void add_refined(const std::vector<int>& ids, const std::vector<std::optional<kitti::Object>>& boxes);
  // V failed on a track this frame: the caller should run the detector on the next frame.
  bool wants_detector() const { return wants_detector_; }

  // The current frame's rows: every track whose last detector attempt and last V attempt (if any) succeeded and
  // whose box is in view, if it was measured on this frame or, coasting on its motion model, has been measured
  // twice (a velocity); the 2D box is the projected 3D box, clipped.
  std::vector<kitti::TrackedObject> frame_output() const;
  const std::vector<Track>& tracks() const { return tracks_; }

 private:
  void measure(Track& t, const kitti::Object& box, const PositionNoise& noise, bool from_detector);
  TrackerOptions opt_;
  geometry::Mat34 P2_;
  int width_, height_;
  int frame_ = -1;
  int next_id_ = 0;
  bool wants_detector_ = false;
  std::vector<Track> tracks_;
};

}  // namespace snvc::track
