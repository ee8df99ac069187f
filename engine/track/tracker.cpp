#include "snvc/track/tracker.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "snvc/error.hpp"
#include "snvc/eval/assignment.hpp"
#include "snvc/geometry/angles.hpp"
#include "snvc/geometry/image_box.hpp"

namespace snvc::track {

namespace {

constexpr double kPi = 3.14159265358979323846;

// The heading change from `from` to `to`, taken modulo pi (a box's heading and its opposite give the same box):
// in [-pi/2, pi/2].
double heading_step(double from, double to) {
  double d = geometry::wrap_pi(to - from);
  if (d > kPi / 2) d -= kPi;
  if (d < -kPi / 2) d += kPi;
  return d;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

void check_box(const kitti::Object& o, const char* what, size_t i) {
  const double v[] = {o.h, o.w, o.l, o.x, o.y, o.z, o.ry};
  for (double x : v)
    if (!std::isfinite(x)) throw Error(std::string(what) + " " + std::to_string(i) + ": a field is not finite");
  if (!(o.h > 0 && o.w > 0 && o.l > 0))
    throw Error(std::string(what) + " " + std::to_string(i) + ": h, w and l must be positive");
}

}  // namespace

Eigen::Matrix2d PositionNoise::covariance(const Eigen::Vector2d& pos) const {
  const double d = pos.norm();
  return ray_covariance(pos, across0 + across1 * d, along0 + along2 * d * d);
}

kitti::Object Track::box() const {
  kitti::Object o;
  o.type = type;
  o.truncated = -1, o.occluded = -1;
  o.h = h, o.w = w, o.l = l;
  o.x = kf.position().x(), o.y = y, o.z = kf.position().y();
  o.ry = ry;
  o.alpha = geometry::alpha_of(o.x, o.z, o.ry);
  o.score = score;
  return o;
}

Tracker::Tracker(const TrackerOptions& options, const geometry::Mat34& P2, int width, int height)
    : opt_(options), P2_(P2), width_(width), height_(height) {
  if (!(opt_.frame_interval_s > 0)) throw Error("tracker: the frame interval must be positive");
  if (width <= 0 || height <= 0) throw Error("tracker: the image size must be positive");
}

void Tracker::next_frame() {
  ++frame_;
  wants_detector_ = false;
  if (frame_ == 0) return;
  const double dt = opt_.frame_interval_s;
  std::vector<Track> kept;
  for (Track& t : tracks_) {
    if (t.detector_misses > opt_.max_detector_misses || t.refiner_misses > opt_.max_refiner_misses) continue;
    t.kf.predict(dt);
    t.since_measured_s += dt;
    t.measured = false;
    if (t.since_measured_s > opt_.max_coast_s + 1e-9) continue;
    if (!geometry::image_box(t.box(), P2_, width_, height_).visible) continue;  // left the view
    kept.push_back(std::move(t));
  }
  tracks_ = std::move(kept);
}

void Tracker::measure(Track& t, const kitti::Object& b, const PositionNoise& noise, bool from_detector) {
  const Eigen::Vector2d pos(b.x, b.z);
  t.kf.update(pos, noise.covariance(pos));
  t.ry = geometry::wrap_pi(t.ry + opt_.heading_smoothing * heading_step(t.ry, b.ry));
  if (from_detector) {
    const double a = opt_.size_smoothing;
    t.h += a * (b.h - t.h), t.w += a * (b.w - t.w), t.l += a * (b.l - t.l), t.y += a * (b.y - t.y);
    t.score = b.score.value_or(t.score);
    t.detector_misses = 0;
  }
  t.refiner_misses = 0;
  t.since_measured_s = 0;
  t.measured = true;
  ++t.hits;
}

void Tracker::add_detections(const std::vector<kitti::Object>& detections) {
  if (frame_ < 0) throw Error("tracker: add_detections before next_frame");
  std::vector<const kitti::Object*> dets;
  for (size_t i = 0; i < detections.size(); ++i) {
    check_box(detections[i], "detection", i);
    if (!detections[i].score) throw Error("detection " + std::to_string(i) + ": no score");
    if (*detections[i].score >= opt_.min_score) dets.push_back(&detections[i]);
  }
  // Gated costs: the squared Mahalanobis distance where it and the centre distance pass their gates.
  constexpr double kForbidden = 1e6;
  std::vector<std::vector<double>> cost(tracks_.size(), std::vector<double>(dets.size(), kForbidden));
  for (size_t r = 0; r < tracks_.size(); ++r)
    for (size_t c = 0; c < dets.size(); ++c) {
      const Eigen::Vector2d pos(dets[c]->x, dets[c]->z);
      const double dist = (pos - tracks_[r].kf.position()).norm();
      const double m2 = tracks_[r].kf.mahalanobis2(pos, opt_.detector.covariance(pos));
      if (dist <= opt_.gate_metres + opt_.gate_speed * tracks_[r].since_measured_s && m2 <= opt_.gate_chi2)
        cost[r][c] = m2;
    }
  std::vector<int> det_of(tracks_.size(), -1);
  std::vector<bool> used(dets.size(), false);
  if (!tracks_.empty() && !dets.empty())
    for (auto [r, c] : eval::min_cost_assignment(cost))
      if (cost[static_cast<size_t>(r)][static_cast<size_t>(c)] < kForbidden)
        det_of[static_cast<size_t>(r)] = c, used[static_cast<size_t>(c)] = true;
  for (size_t r = 0; r < tracks_.size(); ++r) {
    if (det_of[r] >= 0)
      measure(tracks_[r], *dets[static_cast<size_t>(det_of[r])], opt_.detector, true);
    else
      ++tracks_[r].detector_misses;
  }
  // Births, best first, away from every live track (and from the tracks born before them).
  std::vector<size_t> order;
  for (size_t c = 0; c < dets.size(); ++c)
    if (!used[c] && *dets[c]->score >= opt_.birth_score) order.push_back(c);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return *dets[a]->score > *dets[b]->score; });
  Eigen::Vector2d prior = Eigen::Vector2d::Zero();
  std::vector<double> vx, vz;
  for (const Track& t : tracks_)
    if (t.hits >= 2) vx.push_back(t.kf.velocity().x()), vz.push_back(t.kf.velocity().y());
  if (!vx.empty()) prior = Eigen::Vector2d(median(vx), median(vz));
  for (size_t c : order) {
    const kitti::Object& d = *dets[c];
    const Eigen::Vector2d pos(d.x, d.z);
    bool clear = true;
    for (const Track& t : tracks_) clear = clear && (t.kf.position() - pos).norm() >= opt_.birth_clearance;
    if (!clear) continue;
    Track t;
    t.id = next_id_++;
    t.type = d.type;
    t.kf = GroundKalman(pos, opt_.detector.covariance(pos), opt_.motion, prior);
    t.y = d.y, t.h = d.h, t.w = d.w, t.l = d.l, t.ry = d.ry;
    t.score = *d.score;
    t.hits = 1;
    t.measured = true;
    tracks_.push_back(std::move(t));
  }
}

std::vector<kitti::Object> Tracker::predicted_boxes(std::vector<int>* ids, double min_sigma) const {
  std::vector<kitti::Object> out;
  if (ids) ids->clear();
  for (const Track& t : tracks_)
    if (t.detector_misses == 0 &&
        (min_sigma <= 0 || std::sqrt(Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(t.kf.position_covariance())
                                         .eigenvalues()
                                         .maxCoeff()) >= min_sigma)) {
      out.push_back(t.box());
      if (ids) ids->push_back(t.id);
    }
  return out;
}

void Tracker::add_refined(const std::vector<int>& ids, const std::vector<std::optional<kitti::Object>>& boxes) {
  if (frame_ < 0) throw Error("tracker: add_refined before next_frame");
  if (ids.size() != boxes.size()) throw Error("tracker: add_refined needs one result per track id");
  for (size_t i = 0; i < ids.size(); ++i) {
    auto it = std::find_if(tracks_.begin(), tracks_.end(), [&](const Track& t) { return t.id == ids[i]; });
    if (it == tracks_.end()) throw Error("tracker: add_refined for track " + std::to_string(ids[i]) + ", not live");
    if (!boxes[i]) {
      ++it->refiner_misses;
      wants_detector_ = true;
      continue;
    }
    check_box(*boxes[i], "refined box of track", static_cast<size_t>(ids[i]));
    measure(*it, *boxes[i], opt_.refiner, false);
  }
}

std::vector<kitti::TrackedObject> Tracker::frame_output() const {
  std::vector<kitti::TrackedObject> out;
  for (const Track& t : tracks_) {
    if (t.detector_misses != 0 || t.refiner_misses != 0 || (!t.measured && t.hits < 2)) continue;
    kitti::TrackedObject r;
    r.frame = frame_;
    r.track_id = t.id;
    r.object = t.box();
    const geometry::ImageBox ib = geometry::image_box(r.object, P2_, width_, height_);
    if (!ib.visible) continue;
    r.object.box2d = ib.box;
    out.push_back(std::move(r));
  }
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.track_id < b.track_id; });
  return out;
}

}  // namespace snvc::track
