// Photometric stereo alignment of 3D boxes along the viewing ray: a Vernier stage without a network (the cascade's
// `--refine align`; docs/cascade.md, docs/vernier_error_budget.md). M's error is depth along the ray, and depth is
// what the stereo pair measures: each box moves along the ray from the left camera's centre through its centre
// to where the left and right images agree best on its visible faces (the dense alignment of Stereo R-CNN, Li et
// al., CVPR 2019).
//
// Per box (KITTI camera frame: x right, y down, z forward, metres; y = bottom centre; ry about -y):
// - points: where the left camera's pixel rays, every stride_px, hit the cuboid's vertical faces that face the
//   camera (convex: none hides another), within heights [band_lo, band_hi] of h above the bottom (the body; the
//   wheels' gaps and the narrower cabin left out) and the inner (1 - 2 margin) of each face's width; a coarser
//   grid where a box would show more than max_points; points another car hides in the left or the right view
//   (the frame's other detections) left out;
// - the cost of each offset (ops/stereo_cost: the mean |left - right| grey level of the moved points, bilinear);
// - the offset at the minimum within a window of M's depth error, refined by a parabola through it and its
//   neighbours. x and z move by offset * ray;
//   y, the size, the rotation and the score stay (the policy decides how much of the move a box takes).
// tools/stereo_align.py is the same algorithm in numpy (the prototype it was measured with).
#pragma once
#include <Eigen/Core>
#include <functional>
#include <limits>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "snvc/geometry/roi.hpp"
#include "snvc/kitti/calib.hpp"
#include "snvc/vk/context.hpp"

namespace snvc::refine {

struct StereoAlignOptions {
  double band_lo = 0.15, band_hi = 0.55;  // heights used, fractions of h above the box's bottom
  double margin = 0.1;                     // share of each face's width left out at either end
  double stride_px = 2.0;                  // left-image pixel step between rays
  int max_points_per_face = 40000;         // a face filling the image gets a coarser grid of the same extent
  size_t max_points = 2500;                // more per box (a near car: up to ~50,000): the grid once more at
                                           // stride_px * sqrt(N / max_points); 0: no limit
  double search_m = 2.0, step_m = 0.02;    // offsets -search_m .. +search_m along the ray
  // Only offsets with |offset| <= window_m + window_per_m * z (z: the box's depth, m; at most search_m) are
  // candidates: about twice M's depth error at z (σ ≈ 0.2 + 0.03 z m), so a better match of the texture metres
  // away does not pull a box M had right (chosen on the calibration frames; docs/cascade.md). window_m <= 0: none.
  double window_m = 0.4, window_per_m = 0.06;
  size_t min_points = 20;                  // fewer visible points: the box is not aligned
  // Occlusion: a point is left out when the segment from the left or the right camera's centre to it enters an
  // occluder before its last occluder_clear_m metres. The callers pass the frame's other detections with a
  // score >= occluder_min_score as occluders (chosen on the calibration frames; docs/cascade.md).
  double occluder_clear_m = 0.3;
  double occluder_min_score = 0.2;
  double min_inside = 0.3;                 // an offset counts when this share of the points is inside both images
  double follow_search_m = 1.0;            // follow(): offsets -follow_search_m .. +follow_search_m across the ray
};

// The sample points of `box` seen by camera P (3x4), camera frame.
std::vector<Eigen::Vector3d> visible_face_points(const geometry::Box3d& box, const Eigen::Matrix<double, 3, 4>& P,
                                                 const StereoAlignOptions& o = {});

// The centre of camera P: -P[:, :3]^-1 P[:, 3].
Eigen::Vector3d camera_centre(const Eigen::Matrix<double, 3, 4>& P);

// Whether the segment from `from` to `point` enters the cuboid `occluder` more than clear_m metres before `point`
// (slab test in the cuboid's frame).
bool hidden_by(const Eigen::Vector3d& from, const Eigen::Vector3d& point, const geometry::Box3d& occluder,
               double clear_m);

// Whether `occluder` can hide parts of `box`: false when their bird's-eye-view centres are closer than half the
// sum of their longest sides (cars do not overlap: it is the same car or another hypothesis of it).
bool may_occlude(const geometry::Box3d& occluder, const geometry::Box3d& box);

// The offset of the least cost (lam0 + k * step) among those with |offset| <= max_abs, refined by the parabola
// through it and its neighbours when both are candidates with a cost; costs < 0 mean "no cost". nullopt when no
// candidate has one.
std::optional<double> best_offset(const float* costs, int n, double lam0, double step,
                                  double max_abs = std::numeric_limits<double>::infinity());

struct AlignedBox {
  bool aligned = false;    // false: fewer than min_points visible points or no offset with a cost; offset is 0
  double offset = 0;       // metres along ray
  Eigen::Vector3d ray{0, 0, 1};  // unit, the left camera's centre -> the box's centre
  size_t points = 0;       // the visible points the cost used (after occlusion)
  bool hidden = false;     // not aligned because the occluders leave fewer than min_points of enough points:
                           // most often a false detection behind a nearer car (the policy's hidden_score)
  // The box moved by offset along the ray (x and z; the rest unchanged).
  geometry::Box3d moved(const geometry::Box3d& b) const;
};

// Runs ops::stereo_cost on a device; one call per frame with all its boxes.
class StereoAligner {
 public:
  explicit StereoAligner(vk::Context& ctx, const StereoAlignOptions& o = {});
  // left, right: CV_8UC1 grey images of the same size; calib: P2 and P3 of the pair. occluders: boxes that can
  // hide the faces of `boxes` in either view (see may_occlude; a box among them is ignored for itself).
  std::vector<AlignedBox> align(const cv::Mat& left_grey, const cv::Mat& right_grey, const kitti::Calib& calib,
                                const std::vector<geometry::Box3d>& boxes,
                                const std::vector<geometry::Box3d>& occluders = {});
  // Temporal alignment across the viewing ray (snvc track, docs/tracking.md): each box of `now` (this frame's
  // estimate, e.g. after align()) moves horizontally across its viewing ray (AlignedBox::ray: the left camera's
  // ray through its centre turned 90 degrees about y) to where this frame's left image agrees best with the
  // previous frame's left image on the visible faces of `before[i]` (the same car's box on the previous frame,
  // occluders_before hiding parts of it there): the car moves rigidly by now[i] - before[i], heading unchanged.
  // Offsets within +-follow_search_m; otherwise as align().
  std::vector<AlignedBox> follow(const cv::Mat& left_grey, const cv::Mat& previous_left_grey, const kitti::Calib& calib,
                                 const std::vector<geometry::Box3d>& now, const std::vector<geometry::Box3d>& before,
                                 const std::vector<geometry::Box3d>& occluders_before = {});
  const StereoAlignOptions& options() const { return opt_; }
  double seconds() const { return seconds_; }  // time spent in align() and follow(), all calls

 private:
  // visible_face_points of `box` without those the occluders hide from the left camera (and from the right one).
  std::vector<Eigen::Vector3d> masked_points(const geometry::Box3d& box, const kitti::Calib& calib,
                                             const std::vector<geometry::Box3d>& occluders, bool both_cameras,
                                             size_t& unmasked) const;
  // The boxes of one ops::stereo_cost run: points [N, 4] and rows [B, 12] (the op's layout), which box each row is.
  struct CostBatch {
    std::vector<float> pts, rows;
    std::vector<size_t> which;
    // Box b's points p moved by `shift`, its direction res[b].ray, the second image's displacement d; sets
    // res[b].points and .hidden, and leaves the box out below min_points.
    void add(size_t b, const std::vector<Eigen::Vector3d>& p, size_t unmasked, const Eigen::Vector3d& shift,
             const Eigen::Vector3d& d, size_t min_points, std::vector<AlignedBox>& res);
  };
  // ops::stereo_cost of `first` (through P_first) against `second` (through P_second) at offsets -search_m ..
  // search_m; each box's best offset within window(b) into res[b].
  void solve(const cv::Mat& first, const cv::Mat& second, const Eigen::Matrix<double, 3, 4>& P_first,
             const Eigen::Matrix<double, 3, 4>& P_second, const CostBatch& batch, double search_m, bool second_fixed,
             const std::function<double(size_t)>& window, std::vector<AlignedBox>& res);
  vk::Context& ctx_;
  StereoAlignOptions opt_;
  double seconds_ = 0;
};

}  // namespace snvc::refine
