#include "eval/devkit_reference.hpp"

#include <strings.h>

#include <algorithm>
#include <cmath>

#include "snvc/eval/box_overlap.hpp"

namespace snvc::eval::testing {

namespace {

const int kMinH[3] = {40, 25, 25};
const int kMaxOcc[3] = {0, 1, 2};
const double kMaxTrunc[3] = {0.15, 0.3, 0.5};

bool same(const std::string& a, const std::string& b) { return strcasecmp(a.c_str(), b.c_str()) == 0; }

double overlap(Metric m, const kitti::Object& det, const kitti::Object& gt, Overlap c) {
  if (m == Metric::kImage) return image_overlap(det, gt, c);
  if (m == Metric::kBev) return bev_overlap(det, gt, c);
  return box3d_overlap(det, gt, c);
}

struct Clean {
  std::vector<int> ig_gt, ig_det;
  std::vector<const kitti::Object*> dc;
};

Clean clean(const Frame& f, const ClassSpec& spec, int diff, int& n_gt) {
  Clean c;
  for (const auto& g : f.gt) {
    int valid;
    if (same(g.type, spec.name))
      valid = 1;
    else if (same(spec.name, "Pedestrian") && same(g.type, "Person_sitting"))
      valid = 0;
    else if (same(spec.name, "Car") && same(g.type, "Van"))
      valid = 0;
    else
      valid = -1;
    const double height = g.box2d[3] - g.box2d[1];
    const bool ignore = g.occluded > kMaxOcc[diff] || g.truncated > kMaxTrunc[diff] || height <= kMinH[diff];
    if (valid == 1 && !ignore) {
      c.ig_gt.push_back(0);
      ++n_gt;
    } else if (valid == 0 || (valid == 1 && ignore)) {
      c.ig_gt.push_back(1);
    } else {
      c.ig_gt.push_back(-1);
    }
    if (same(g.type, "DontCare")) c.dc.push_back(&g);
  }
  for (const auto& d : f.det) {
    const int height = static_cast<int>(std::fabs(d.box2d[1] - d.box2d[3]));
    if (height < kMinH[diff])
      c.ig_det.push_back(1);
    else if (same(d.type, spec.name))
      c.ig_det.push_back(0);
    else
      c.ig_det.push_back(-1);
  }
  return c;
}

struct Stats {
  int tp = 0, fp = 0, fn = 0;
  double similarity = 0;
  std::vector<double> v;
};

Stats statistics(const Frame& f, const Clean& c, const ClassSpec& spec, Metric m, bool with_fp, bool aos,
                 double thresh) {
  const double kNone = -10000000;
  Stats s;
  std::vector<bool> assigned(f.det.size(), false), low(f.det.size(), false);
  std::vector<double> delta;
  if (with_fp)
    for (size_t j = 0; j < f.det.size(); ++j) low[j] = *f.det[j].score < thresh;
  for (size_t i = 0; i < f.gt.size(); ++i) {
    if (c.ig_gt[i] == -1) continue;
    int idx = -1;
    double valid = kNone, best = 0;
    bool took_ignored = false;
    for (size_t j = 0; j < f.det.size(); ++j) {
      if (c.ig_det[j] == -1 || assigned[j] || low[j]) continue;
      const double o = overlap(m, f.det[j], f.gt[i], Overlap::kUnion);
      const double score = *f.det[j].score;
      if (!with_fp && o > spec.min_overlap && score > valid) {
        idx = static_cast<int>(j);
        valid = score;
      } else if (with_fp && o > spec.min_overlap && (o > best || took_ignored) && c.ig_det[j] == 0) {
        best = o;
        idx = static_cast<int>(j);
        valid = 1;
        took_ignored = false;
      } else if (with_fp && o > spec.min_overlap && valid == kNone && c.ig_det[j] == 1) {
        idx = static_cast<int>(j);
        valid = 1;
        took_ignored = true;
      }
    }
    if (valid == kNone && c.ig_gt[i] == 0) {
      ++s.fn;
    } else if (valid != kNone && (c.ig_gt[i] == 1 || c.ig_det[idx] == 1)) {
      assigned[idx] = true;
    } else if (valid != kNone) {
      ++s.tp;
      s.v.push_back(*f.det[idx].score);
      delta.push_back(f.gt[i].alpha - f.det[idx].alpha);
      assigned[idx] = true;
    }
  }
  if (with_fp) {
    for (size_t j = 0; j < f.det.size(); ++j)
      if (!(assigned[j] || c.ig_det[j] != 0 || low[j])) ++s.fp;
    int stuff = 0;
    for (const auto* dc : c.dc)
      for (size_t j = 0; j < f.det.size(); ++j) {
        if (assigned[j] || c.ig_det[j] != 0 || low[j]) continue;
        if (overlap(m, f.det[j], *dc, Overlap::kFirstBox) > spec.min_overlap) {
          assigned[j] = true;
          ++stuff;
        }
      }
    s.fp -= stuff;
    if (aos) {
      double sum = 0;
      for (double d : delta) sum += (1.0 + std::cos(d)) / 2.0;
      s.similarity = (s.tp > 0 || s.fp > 0) ? sum : -1;
    }
  }
  return s;
}

}  // namespace

ReferenceCurves reference_curve(const std::vector<Frame>& frames, const ClassSpec& spec, Metric metric,
                                int difficulty, bool compute_aos) {
  ReferenceCurves out;
  std::vector<Clean> cleaned;
  std::vector<double> v;
  for (const auto& f : frames) {
    cleaned.push_back(clean(f, spec, difficulty, out.n_gt));
    const Stats s = statistics(f, cleaned.back(), spec, metric, false, false, 0);
    v.insert(v.end(), s.v.begin(), s.v.end());
  }
  // Score thresholds, written out again rather than calling recall_thresholds().
  std::sort(v.begin(), v.end(), [](double a, double b) { return a > b; });
  std::vector<double> thresholds;
  double current = 0;
  for (size_t i = 0; i < v.size(); ++i) {
    const double l = (i + 1.0) / out.n_gt;
    const double r = i + 1 < v.size() ? (i + 2.0) / out.n_gt : l;
    if (r - current < current - l && i + 1 < v.size()) continue;
    thresholds.push_back(v[i]);
    current += 1.0 / 40.0;
  }
  std::vector<Stats> pr(thresholds.size());
  for (size_t i = 0; i < frames.size(); ++i)
    for (size_t t = 0; t < thresholds.size(); ++t) {
      const Stats s = statistics(frames[i], cleaned[i], spec, metric, true, compute_aos, thresholds[t]);
      pr[t].tp += s.tp;
      pr[t].fp += s.fp;
      pr[t].fn += s.fn;
      if (s.similarity != -1) pr[t].similarity += s.similarity;
    }
  for (size_t t = 0; t < thresholds.size() && t < out.precision.size(); ++t) {
    out.precision[t] = pr[t].tp / static_cast<double>(pr[t].tp + pr[t].fp);
    if (compute_aos) out.aos[t] = pr[t].similarity / static_cast<double>(pr[t].tp + pr[t].fp);
  }
  for (size_t t = 0; t < thresholds.size() && t < out.precision.size(); ++t) {
    out.precision[t] = *std::max_element(out.precision.begin() + static_cast<long>(t), out.precision.end());
    out.aos[t] = *std::max_element(out.aos.begin() + static_cast<long>(t), out.aos.end());
  }
  return out;
}

}  // namespace snvc::eval::testing
