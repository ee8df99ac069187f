// The KITTI object metrics. The algorithm is the devkit's (see kitti_eval.hpp); what differs is only how the
// work is organised: overlaps are computed once per frame, class and metric (not once per difficulty and
// score threshold), and only for the objects that can take part (ground truth of the class or its neighbour,
// detections of the class or below the minimum height). Every decision the devkit makes is kept, in its
// order, so the counts and curves are the devkit's.
#include "snvc/eval/kitti_eval.hpp"

#include <strings.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>

#include "snvc/error.hpp"
#include "snvc/eval/box_overlap.hpp"

namespace snvc::eval {

namespace {

constexpr int kMinHeight[kNumDifficulties] = {40, 25, 25};
constexpr int kMaxOcclusion[kNumDifficulties] = {0, 1, 2};
constexpr double kMaxTruncation[kNumDifficulties] = {0.15, 0.3, 0.5};
constexpr double kNoDetection = -10000000;  // the devkit's NO_DETECTION sentinel score

bool iequals(const std::string& a, const char* b) { return strcasecmp(a.c_str(), b) == 0; }

// The devkit stores a detection's 2D height in an int32_t: fabs(top - bottom) truncated toward zero.
int32_t truncated_height(const kitti::Object& d) {
  const double h = std::fabs(d.box2d[1] - d.box2d[3]);
  return h >= 2147483647.0 ? INT32_MAX : static_cast<int32_t>(h);
}

// The objects of one frame that take part in the evaluation of one class and metric.
struct FrameCache {
  // Ground truth of the class (valid_class 1) or of its neighbouring class (0), in file order.
  std::vector<int8_t> gt_class;
  std::vector<double> gt_height, gt_truncation, gt_alpha;
  std::vector<int> gt_occlusion;
  // Detections of the class, or of any class with a truncated height below the easy minimum (40 px; these
  // are "ignored" detections, ignored_det = 1, that the devkit still matches), in file order.
  std::vector<int8_t> det_class;
  std::vector<int32_t> det_height;
  std::vector<double> det_score, det_alpha;
  std::vector<uint8_t> det_in_dontcare;  // overlaps some DontCare area by more than the class's min overlap
  std::vector<double> overlap;           // overlap[g * n_det + d] (intersection over union)

  size_t n_gt() const { return gt_class.size(); }
  size_t n_det() const { return det_class.size(); }
};

using OverlapFn = double (*)(const kitti::Object&, const kitti::Object&, Overlap);

OverlapFn overlap_fn(Metric m) {
  switch (m) {
    case Metric::kImage:
      return image_overlap;
    case Metric::kBev:
      return bev_overlap;
    case Metric::kBox3d:
      return box3d_overlap;
  }
  return image_overlap;
}

// valid_class of the devkit's cleanData for a ground truth type: 1 = the class, 0 = neighbouring class
// (Van for Car, Person_sitting for Pedestrian), -1 = anything else.
int gt_valid_class(const std::string& type, const ClassSpec& spec) {
  if (iequals(type, spec.name.c_str())) return 1;
  if (iequals(spec.name, "Pedestrian") && iequals(type, "Person_sitting")) return 0;
  if (iequals(spec.name, "Car") && iequals(type, "Van")) return 0;
  return -1;
}

FrameCache build_cache(const Frame& f, const ClassSpec& spec, Metric metric) {
  const OverlapFn fn = overlap_fn(metric);
  FrameCache c;
  std::vector<const kitti::Object*> gts, dets;
  for (const auto& g : f.gt) {
    const int vc = gt_valid_class(g.type, spec);
    if (vc < 0) continue;
    gts.push_back(&g);
    c.gt_class.push_back(static_cast<int8_t>(vc));
    c.gt_height.push_back(g.box2d[3] - g.box2d[1]);
    c.gt_truncation.push_back(g.truncated);
    c.gt_occlusion.push_back(g.occluded);
    c.gt_alpha.push_back(g.alpha);
  }
  for (const auto& d : f.det) {
    const bool is_class = iequals(d.type, spec.name.c_str());
    const int32_t h = truncated_height(d);
    if (!is_class && h >= kMinHeight[0]) continue;  // ignored_det = -1 at every difficulty
    dets.push_back(&d);
    c.det_class.push_back(is_class ? 1 : 0);
    c.det_height.push_back(h);
    c.det_score.push_back(d.score.value_or(0.0));
    c.det_alpha.push_back(d.alpha);
    uint8_t in_dc = 0;
    if (is_class) {  // only detections with ignored_det = 0 are checked against DontCare areas
      for (const auto& g : f.gt)
        if (iequals(g.type, "DontCare") && fn(d, g, Overlap::kFirstBox) > spec.min_overlap) {
          in_dc = 1;
          break;
        }
    }
    c.det_in_dontcare.push_back(in_dc);
  }
  c.overlap.resize(gts.size() * dets.size());
  for (size_t g = 0; g < gts.size(); ++g)
    for (size_t d = 0; d < dets.size(); ++d)
      c.overlap[g * dets.size() + d] = fn(*dets[d], *gts[g], Overlap::kUnion);
  return c;
}

// Per-difficulty flags of the devkit's cleanData: ignored_gt 0 (counts) / 1 (ignored), ignored_det 0 / 1 /
// -1.
void clean(const FrameCache& c, int diff, std::vector<int8_t>& ig_gt, std::vector<int8_t>& ig_det,
           int& n_gt) {
  ig_gt.resize(c.n_gt());
  for (size_t g = 0; g < c.n_gt(); ++g) {
    const bool ignore = c.gt_occlusion[g] > kMaxOcclusion[diff] ||
                        c.gt_truncation[g] > kMaxTruncation[diff] || c.gt_height[g] <= kMinHeight[diff];
    if (c.gt_class[g] == 1 && !ignore) {
      ig_gt[g] = 0;
      ++n_gt;
    } else {
      ig_gt[g] = 1;
    }
  }
  ig_det.resize(c.n_det());
  for (size_t d = 0; d < c.n_det(); ++d)
    ig_det[d] = c.det_height[d] < kMinHeight[diff] ? 1 : (c.det_class[d] ? 0 : -1);
}

struct Stat {
  int tp = 0, fp = 0, fn = 0;
  double similarity = 0;  // -1: neither TP nor FP in this frame (not accumulated)
};

// computeStatistics without false positives: collects the scores of the true positives.
void recall_pass(const FrameCache& c, const std::vector<int8_t>& ig_gt, const std::vector<int8_t>& ig_det,
                 double min_overlap, std::vector<uint8_t>& assigned, std::vector<double>& v) {
  const size_t nd = c.n_det();
  assigned.assign(nd, 0);
  for (size_t g = 0; g < c.n_gt(); ++g) {
    int det_idx = -1;
    double valid = kNoDetection;
    const double* ov = c.overlap.data() + g * nd;
    for (size_t d = 0; d < nd; ++d) {
      if (ig_det[d] == -1 || assigned[d]) continue;
      if (ov[d] > min_overlap && c.det_score[d] > valid) {
        det_idx = static_cast<int>(d);
        valid = c.det_score[d];
      }
    }
    if (valid == kNoDetection) continue;  // a false negative if ig_gt == 0; not needed here
    assigned[det_idx] = 1;
    if (ig_gt[g] == 1 || ig_det[det_idx] == 1) continue;
    v.push_back(c.det_score[det_idx]);
  }
}

// computeStatistics with false positives at one score threshold.
Stat pr_pass(const FrameCache& c, const std::vector<int8_t>& ig_gt, const std::vector<int8_t>& ig_det,
             double min_overlap, double thresh, bool compute_aos, std::vector<uint8_t>& assigned) {
  Stat s;
  const size_t nd = c.n_det();
  assigned.assign(nd, 0);
  double similarity = 0;
  for (size_t g = 0; g < c.n_gt(); ++g) {
    int det_idx = -1;
    double valid = kNoDetection;
    double max_overlap = 0;
    bool assigned_ignored_det = false;
    const double* ov = c.overlap.data() + g * nd;
    for (size_t d = 0; d < nd; ++d) {
      if (ig_det[d] == -1 || assigned[d] || c.det_score[d] < thresh) continue;
      const double o = ov[d];
      if (!(o > min_overlap)) continue;
      if ((o > max_overlap || assigned_ignored_det) && ig_det[d] == 0) {
        max_overlap = o;
        det_idx = static_cast<int>(d);
        valid = 1;
        assigned_ignored_det = false;
      } else if (valid == kNoDetection && ig_det[d] == 1) {
        det_idx = static_cast<int>(d);
        valid = 1;
        assigned_ignored_det = true;
      }
    }
    if (valid == kNoDetection) {
      if (ig_gt[g] == 0) ++s.fn;
    } else if (ig_gt[g] == 1 || ig_det[det_idx] == 1) {
      assigned[det_idx] = 1;
    } else {
      ++s.tp;
      if (compute_aos) similarity += (1.0 + std::cos(c.gt_alpha[g] - c.det_alpha[det_idx])) / 2.0;
      assigned[det_idx] = 1;
    }
  }
  // False positives: unassigned detections of the class at or above the threshold, less those in DontCare.
  for (size_t d = 0; d < nd; ++d)
    if (!assigned[d] && ig_det[d] == 0 && !(c.det_score[d] < thresh) && !c.det_in_dontcare[d]) ++s.fp;
  if (compute_aos) s.similarity = (s.tp > 0 || s.fp > 0) ? similarity : -1;
  return s;
}

CurveResult eval_curve(const std::vector<FrameCache>& caches, const ClassSpec& spec, int diff,
                       bool compute_aos) {
  CurveResult r;
  std::vector<std::vector<int8_t>> ig_gt(caches.size()), ig_det(caches.size());
  std::vector<double> v;
  std::vector<uint8_t> assigned;
  for (size_t i = 0; i < caches.size(); ++i) {
    clean(caches[i], diff, ig_gt[i], ig_det[i], r.n_gt);
    recall_pass(caches[i], ig_gt[i], ig_det[i], spec.min_overlap, assigned, v);
  }
  r.thresholds = recall_thresholds(std::move(v), r.n_gt);
  const size_t nt = r.thresholds.size();
  r.n_thresholds = static_cast<int>(nt);
  std::vector<Stat> pr(nt);
  for (size_t i = 0; i < caches.size(); ++i) {
    if (caches[i].n_gt() == 0 && caches[i].n_det() == 0) continue;  // contributes nothing
    for (size_t t = 0; t < nt; ++t) {
      const Stat s =
          pr_pass(caches[i], ig_gt[i], ig_det[i], spec.min_overlap, r.thresholds[t], compute_aos, assigned);
      pr[t].tp += s.tp;
      pr[t].fp += s.fp;
      pr[t].fn += s.fn;
      if (s.similarity != -1) pr[t].similarity += s.similarity;
    }
  }
  // The devkit's arrays have N_SAMPLE_PTS entries; more thresholds than that cannot occur (at most one per
  // 1/40 of recall, see recall_thresholds), so extra ones would be a bug here.
  if (nt > static_cast<size_t>(kSamplePoints)) throw Error("kitti eval: more than 41 score thresholds");
  r.precision.fill(0);
  r.aos.fill(0);
  r.recall.fill(0);
  for (size_t t = 0; t < nt; ++t) {
    r.recall[t] = pr[t].tp / static_cast<double>(pr[t].tp + pr[t].fn);
    r.precision[t] = pr[t].tp / static_cast<double>(pr[t].tp + pr[t].fp);
    if (compute_aos) r.aos[t] = pr[t].similarity / static_cast<double>(pr[t].tp + pr[t].fp);
  }
  for (size_t t = 0; t < nt; ++t) {
    r.precision[t] = *std::max_element(r.precision.begin() + static_cast<long>(t), r.precision.end());
    if (compute_aos) r.aos[t] = *std::max_element(r.aos.begin() + static_cast<long>(t), r.aos.end());
  }
  return r;
}

}  // namespace

const char* metric_name(Metric m) {
  switch (m) {
    case Metric::kImage:
      return "2d";
    case Metric::kBev:
      return "bev";
    case Metric::kBox3d:
      return "3d";
  }
  return "?";
}

const char* difficulty_name(int d) {
  static const char* kNames[kNumDifficulties] = {"easy", "moderate", "hard"};
  return d >= 0 && d < kNumDifficulties ? kNames[d] : "?";
}

ClassSpec class_spec(const std::string& name) {
  static const ClassSpec kSpecs[] = {{"Car", 0.7}, {"Pedestrian", 0.5}, {"Cyclist", 0.5}};
  for (const auto& s : kSpecs)
    if (iequals(name, s.name.c_str())) return s;
  throw Error("unknown class '" + name + "': the KITTI benchmark evaluates Car, Pedestrian and Cyclist");
}

double ap_r11(const Curve& c) {
  double sum = 0;
  for (int i = 0; i < kSamplePoints; i += 4) sum += c[i];
  return sum / 11.0 * 100.0;
}

double ap_r40(const Curve& c) {
  double sum = 0;
  for (int i = 1; i < kSamplePoints; ++i) sum += c[i];
  return sum / 40.0 * 100.0;
}

std::vector<double> recall_thresholds(std::vector<double> v, int n_gt) {
  std::sort(v.begin(), v.end(), std::greater<double>());
  const double n = n_gt;
  std::vector<double> t;
  double current = 0;
  for (size_t i = 0; i < v.size(); ++i) {
    const bool last = i + 1 == v.size();
    const double l = static_cast<double>(i + 1) / n;
    const double r = last ? l : static_cast<double>(i + 2) / n;
    // Skip this score when the next one's recall is closer to the current sample position.
    if ((r - current) < (current - l) && !last) continue;
    t.push_back(v[i]);
    current += 1.0 / (kSamplePoints - 1.0);
  }
  return t;
}

EvalResult evaluate(const std::vector<Frame>& frames, const std::vector<std::string>& classes) {
  EvalResult res;
  res.frames = static_cast<int>(frames.size());
  for (const auto& f : frames)
    for (const auto& d : f.det) {
      if (!d.score) throw Error("frame " + f.id + ": a detection without a score");
      if (d.alpha == -10) res.aos_valid = false;
    }
  for (const auto& name : classes) {
    ClassResult cr;
    cr.spec = class_spec(name);
    for (const auto& f : frames)
      for (const auto& d : f.det) {
        if (!iequals(d.type, cr.spec.name.c_str())) continue;
        if (d.box2d[0] >= 0) cr.evaluated[0] = true;
        if (d.x != -1000 && d.z != -1000 && d.w > 0 && d.l > 0) cr.evaluated[1] = true;
        if (d.x != -1000 && d.y != -1000 && d.z != -1000 && d.h > 0 && d.w > 0 && d.l > 0)
          cr.evaluated[2] = true;
      }
    cr.aos_evaluated = cr.evaluated[0] && res.aos_valid;
    for (int m = 0; m < kNumMetrics; ++m) {
      if (!cr.evaluated[m]) continue;
      std::vector<FrameCache> caches;
      caches.reserve(frames.size());
      for (const auto& f : frames) caches.push_back(build_cache(f, cr.spec, static_cast<Metric>(m)));
      const bool aos = m == 0 && cr.aos_evaluated;
      for (int d = 0; d < kNumDifficulties; ++d) cr.curves[m][d] = eval_curve(caches, cr.spec, d, aos);
    }
    res.classes.push_back(std::move(cr));
  }
  return res;
}

}  // namespace snvc::eval
