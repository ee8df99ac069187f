#include "snvc/eval/tracking_eval.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <map>
#include <set>

#include "snvc/error.hpp"
#include "snvc/eval/assignment.hpp"
#include "snvc/eval/box_overlap.hpp"

namespace snvc::eval {

namespace {

using Matrix = std::vector<std::vector<double>>;
constexpr double kEps = std::numeric_limits<double>::epsilon();  // numpy's finfo('float').eps, as TrackEval uses it
constexpr double kThreshold = 0.5;                               // CLEAR and Identity
constexpr int kMaxOcclusion = 2, kMaxTruncation = 0;             // KITTI ground truth evaluated
constexpr double kMinHeight = 25;                                // px: smaller unmatched tracker boxes are dropped

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

Matrix zeros(size_t r, size_t c) { return Matrix(r, std::vector<double>(c, 0.0)); }

// TrackEval's _calculate_box_ious (x0y0x1y1), including its guards for empty boxes and unions.
double box_iou(const std::array<double, 4>& a, const std::array<double, 4>& b) {
  const double iw = std::max(std::min(a[2], b[2]) - std::max(a[0], b[0]), 0.0);
  const double ih = std::max(std::min(a[3], b[3]) - std::max(a[1], b[1]), 0.0);
  double inter = iw * ih;
  const double area1 = (a[2] - a[0]) * (a[3] - a[1]), area2 = (b[2] - b[0]) * (b[3] - b[1]);
  double uni = area1 + area2 - inter;
  if (area1 <= kEps || area2 <= kEps || uni <= kEps) inter = 0;
  if (uni <= kEps) uni = 1;
  return inter / uni;
}

double box_ioa(const std::array<double, 4>& a, const std::array<double, 4>& region) {
  const double iw = std::max(std::min(a[2], region[2]) - std::max(a[0], region[0]), 0.0);
  const double ih = std::max(std::min(a[3], region[3]) - std::max(a[1], region[1]), 0.0);
  const double area = (a[2] - a[0]) * (a[3] - a[1]);
  return area > kEps ? iw * ih / area : 0.0;
}

// One frame after preprocessing: contiguous ids and the gt x tracker similarities.
struct Frame {
  std::vector<int> gt, tr;
  Matrix sim;
};
struct Sequence {
  std::vector<Frame> frames;
  int gt_ids = 0, tr_ids = 0;
  long gt_dets = 0, tr_dets = 0;
};

Sequence preprocess(const TrackingSequence& s, TrackSimilarity kind) {
  struct Gt {
    int id;
    bool car;
    int trunc, occ;
    const kitti::Object* o;
  };
  struct Tr {
    int id;
    const kitti::Object* o;
  };
  const size_t T = static_cast<size_t>(s.frames);
  std::vector<std::vector<Gt>> gts(T);
  std::vector<std::vector<Tr>> trs(T);
  std::vector<std::vector<std::array<double, 4>>> ignore(T);
  auto frame_of = [&](const kitti::TrackedObject& r, const char* what) {
    if (r.frame < 0 || r.frame >= s.frames)
      throw Error(s.name + ": " + what + " row of frame " + std::to_string(r.frame) + ", but the sequence has " +
                  std::to_string(s.frames) + " frames");
    return static_cast<size_t>(r.frame);
  };
  for (const auto& r : s.gt) {
    const size_t t = frame_of(r, "a ground-truth");
    const std::string type = lower(r.object.type);
    if (type == "dontcare") {
      ignore[t].push_back(r.object.box2d);
      continue;
    }
    if (r.track_id < 0 || (type != "car" && type != "van")) continue;
    // TrackEval reads the truncation column as float, then int (towards zero).
    gts[t].push_back({r.track_id, type == "car", static_cast<int>(r.object.truncated), r.object.occluded, &r.object});
  }
  for (const auto& r : s.tracker) {
    const size_t t = frame_of(r, "a tracker");
    if (r.track_id < 0 || lower(r.object.type) != "car") continue;
    trs[t].push_back({r.track_id, &r.object});
  }
  auto similarity = [&](const kitti::Object& g, const kitti::Object& d) {
    return kind == TrackSimilarity::kBox2d ? box_iou(g.box2d, d.box2d) : box3d_overlap(d, g);
  };
  Sequence out;
  out.frames.resize(T);
  std::set<int> gt_unique, tr_unique;
  std::vector<std::vector<int>> gt_raw(T), tr_raw(T);
  for (size_t t = 0; t < T; ++t) {
    const auto& G = gts[t];
    const auto& D = trs[t];
    Matrix sim = zeros(G.size(), D.size());
    for (size_t i = 0; i < G.size(); ++i)
      for (size_t j = 0; j < D.size(); ++j) sim[i][j] = similarity(*G[i].o, *D[j].o);
    std::vector<char> remove(D.size(), 0), matched(D.size(), 0);
    if (!G.empty() && !D.empty()) {
      Matrix cost = zeros(G.size(), D.size());
      for (size_t i = 0; i < G.size(); ++i)
        for (size_t j = 0; j < D.size(); ++j) cost[i][j] = -(sim[i][j] < 0.5 - kEps ? 0.0 : sim[i][j]);
      for (const auto& [i, j] : min_cost_assignment(cost)) {
        if (!(-cost[static_cast<size_t>(i)][static_cast<size_t>(j)] > kEps)) continue;
        matched[static_cast<size_t>(j)] = 1;
        const Gt& g = G[static_cast<size_t>(i)];
        if (!g.car || g.occ > kMaxOcclusion + kEps || g.trunc > kMaxTruncation + kEps) remove[static_cast<size_t>(j)] = 1;
      }
    }
    for (size_t j = 0; j < D.size(); ++j) {
      if (matched[j]) continue;
      const auto& b = D[j].o->box2d;
      bool drop = b[3] - b[1] <= kMinHeight + kEps;
      for (const auto& region : ignore[t]) drop = drop || box_ioa(b, region) > 0.5 + kEps;
      if (drop) remove[j] = 1;
    }
    Frame& f = out.frames[t];
    std::vector<size_t> keep_d;
    for (size_t j = 0; j < D.size(); ++j)
      if (!remove[j]) keep_d.push_back(j), tr_raw[t].push_back(D[j].id);
    for (size_t i = 0; i < G.size(); ++i) {
      if (!(G[i].occ <= kMaxOcclusion && G[i].trunc <= kMaxTruncation && G[i].car)) continue;
      gt_raw[t].push_back(G[i].id);
      std::vector<double> row;
      for (size_t j : keep_d) row.push_back(sim[i][j]);
      f.sim.push_back(row);
    }
    for (int id : gt_raw[t]) gt_unique.insert(id);
    for (int id : tr_raw[t]) tr_unique.insert(id);
    out.gt_dets += static_cast<long>(gt_raw[t].size());
    out.tr_dets += static_cast<long>(tr_raw[t].size());
    for (const auto* ids : {&gt_raw[t], &tr_raw[t]})
      if (std::set<int>(ids->begin(), ids->end()).size() != ids->size())
        throw Error(s.name + ": frame " + std::to_string(t) + " has a " + (ids == &gt_raw[t] ? "ground-truth" : "tracker") +
                    " track id twice");
  }
  std::map<int, int> gmap, tmap;
  for (int id : gt_unique) gmap.emplace(id, static_cast<int>(gmap.size()));
  for (int id : tr_unique) tmap.emplace(id, static_cast<int>(tmap.size()));
  for (size_t t = 0; t < T; ++t) {
    for (int id : gt_raw[t]) out.frames[t].gt.push_back(gmap.at(id));
    for (int id : tr_raw[t]) out.frames[t].tr.push_back(tmap.at(id));
  }
  out.gt_ids = static_cast<int>(gmap.size());
  out.tr_ids = static_cast<int>(tmap.size());
  return out;
}

struct Hota {
  std::array<double, kHotaAlphas> tp{}, fn{}, fp{}, assa{}, assre{}, asspr{}, loca{};
};

double alpha_of(int a) { return 0.05 * (a + 1); }  // np.arange(0.05, 0.99, 0.05)

Hota hota_sequence(const Sequence& d) {
  Hota r;
  if (d.tr_dets == 0) {
    r.fn.fill(static_cast<double>(d.gt_dets));
    r.loca.fill(1.0);
    return r;
  }
  if (d.gt_dets == 0) {
    r.fp.fill(static_cast<double>(d.tr_dets));
    r.loca.fill(1.0);
    return r;
  }
  const size_t G = static_cast<size_t>(d.gt_ids), D = static_cast<size_t>(d.tr_ids);
  Matrix potential = zeros(G, D);
  std::vector<double> gt_count(G, 0), tr_count(D, 0);
  for (const Frame& f : d.frames) {
    const size_t n = f.gt.size(), m = f.tr.size();
    std::vector<double> rs(n, 0), cs(m, 0);
    for (size_t i = 0; i < n; ++i)
      for (size_t j = 0; j < m; ++j) rs[i] += f.sim[i][j], cs[j] += f.sim[i][j];
    for (size_t i = 0; i < n; ++i)
      for (size_t j = 0; j < m; ++j) {
        const double denom = cs[j] + rs[i] - f.sim[i][j];
        if (denom > kEps)
          potential[static_cast<size_t>(f.gt[i])][static_cast<size_t>(f.tr[j])] += f.sim[i][j] / denom;
      }
    for (int g : f.gt) gt_count[static_cast<size_t>(g)] += 1;
    for (int t : f.tr) tr_count[static_cast<size_t>(t)] += 1;
  }
  Matrix align = zeros(G, D);
  for (size_t g = 0; g < G; ++g)
    for (size_t t = 0; t < D; ++t)
      align[g][t] = potential[g][t] / (gt_count[g] + tr_count[t] - potential[g][t]);
  std::vector<Matrix> matches(kHotaAlphas, zeros(G, D));
  for (const Frame& f : d.frames) {
    const size_t n = f.gt.size(), m = f.tr.size();
    if (n == 0) {
      for (auto& v : r.fp) v += static_cast<double>(m);
      continue;
    }
    if (m == 0) {
      for (auto& v : r.fn) v += static_cast<double>(n);
      continue;
    }
    Matrix cost = zeros(n, m);
    for (size_t i = 0; i < n; ++i)
      for (size_t j = 0; j < m; ++j)
        cost[i][j] = -(align[static_cast<size_t>(f.gt[i])][static_cast<size_t>(f.tr[j])] * f.sim[i][j]);
    const auto pairs = min_cost_assignment(cost);
    for (int a = 0; a < kHotaAlphas; ++a) {
      double k = 0;
      for (const auto& [i, j] : pairs) {
        const double s = f.sim[static_cast<size_t>(i)][static_cast<size_t>(j)];
        if (!(s >= alpha_of(a) - kEps)) continue;
        ++k;
        r.loca[static_cast<size_t>(a)] += s;
        matches[static_cast<size_t>(a)][static_cast<size_t>(f.gt[static_cast<size_t>(i)])]
               [static_cast<size_t>(f.tr[static_cast<size_t>(j)])] += 1;
      }
      r.tp[static_cast<size_t>(a)] += k;
      r.fn[static_cast<size_t>(a)] += static_cast<double>(n) - k;
      r.fp[static_cast<size_t>(a)] += static_cast<double>(m) - k;
    }
  }
  for (size_t a = 0; a < kHotaAlphas; ++a) {
    double sa = 0, sre = 0, spr = 0;
    for (size_t g = 0; g < G; ++g)
      for (size_t t = 0; t < D; ++t) {
        const double c = matches[a][g][t];
        if (c == 0) continue;
        sa += c * c / std::max(1.0, gt_count[g] + tr_count[t] - c);
        sre += c * c / std::max(1.0, gt_count[g]);
        spr += c * c / std::max(1.0, tr_count[t]);
      }
    const double tp = std::max(1.0, r.tp[a]);
    r.assa[a] = sa / tp, r.assre[a] = sre / tp, r.asspr[a] = spr / tp;
    r.loca[a] = std::max(1e-10, r.loca[a]) / std::max(1e-10, r.tp[a]);
  }
  return r;
}

struct Clear {
  double tp = 0, fn = 0, fp = 0, idsw = 0, mt = 0, pt = 0, ml = 0, frag = 0, motp_sum = 0;
};

Clear clear_sequence(const Sequence& d) {
  Clear r;
  if (d.tr_dets == 0) {
    r.fn = static_cast<double>(d.gt_dets), r.ml = d.gt_ids;
    return r;
  }
  if (d.gt_dets == 0) {
    r.fp = static_cast<double>(d.tr_dets);
    return r;
  }
  const size_t G = static_cast<size_t>(d.gt_ids);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> id_count(G, 0), matched_count(G, 0), frag_count(G, 0), prev_tr(G, nan), prev_step(G, nan);
  for (const Frame& f : d.frames) {
    const size_t n = f.gt.size(), m = f.tr.size();
    if (n == 0) {
      r.fp += static_cast<double>(m);
      continue;
    }
    if (m == 0) {
      r.fn += static_cast<double>(n);
      for (int g : f.gt) id_count[static_cast<size_t>(g)] += 1;
      continue;
    }
    Matrix score = zeros(n, m);
    for (size_t i = 0; i < n; ++i)
      for (size_t j = 0; j < m; ++j) {
        const double s = f.sim[i][j];
        const double cont = prev_step[static_cast<size_t>(f.gt[i])] == f.tr[j] ? 1.0 : 0.0;  // NaN compares false
        score[i][j] = s < kThreshold - kEps ? 0.0 : 1000 * cont + s;
      }
    Matrix cost = zeros(n, m);
    for (size_t i = 0; i < n; ++i)
      for (size_t j = 0; j < m; ++j) cost[i][j] = -score[i][j];
    std::vector<std::pair<int, int>> pairs;
    for (const auto& p : min_cost_assignment(cost))
      if (score[static_cast<size_t>(p.first)][static_cast<size_t>(p.second)] > kEps) pairs.push_back(p);
    for (const auto& [i, j] : pairs) {
      const size_t g = static_cast<size_t>(f.gt[static_cast<size_t>(i)]);
      const double tr = f.tr[static_cast<size_t>(j)];
      if (!std::isnan(prev_tr[g]) && prev_tr[g] != tr) r.idsw += 1;
    }
    for (int g : f.gt) id_count[static_cast<size_t>(g)] += 1;
    std::vector<char> was_untracked(G);
    for (size_t g = 0; g < G; ++g) was_untracked[g] = std::isnan(prev_step[g]);
    std::fill(prev_step.begin(), prev_step.end(), nan);
    for (const auto& [i, j] : pairs) {
      const size_t g = static_cast<size_t>(f.gt[static_cast<size_t>(i)]);
      matched_count[g] += 1;
      prev_tr[g] = f.tr[static_cast<size_t>(j)];
      prev_step[g] = f.tr[static_cast<size_t>(j)];
      r.motp_sum += f.sim[static_cast<size_t>(i)][static_cast<size_t>(j)];
    }
    for (size_t g = 0; g < G; ++g) frag_count[g] += was_untracked[g] && !std::isnan(prev_step[g]);
    r.tp += static_cast<double>(pairs.size());
    r.fn += static_cast<double>(n - pairs.size());
    r.fp += static_cast<double>(m - pairs.size());
  }
  for (size_t g = 0; g < G; ++g) {
    if (id_count[g] > 0) {
      const double ratio = matched_count[g] / id_count[g];
      r.mt += ratio > 0.8;
      r.pt += ratio >= 0.2 && !(ratio > 0.8);
    }
    if (frag_count[g] > 0) r.frag += frag_count[g] - 1;
  }
  r.ml = d.gt_ids - r.mt - r.pt;
  return r;
}

struct Identity {
  double idtp = 0, idfn = 0, idfp = 0;
};

Identity identity_sequence(const Sequence& d) {
  Identity r;
  if (d.tr_dets == 0) {
    r.idfn = static_cast<double>(d.gt_dets);
    return r;
  }
  if (d.gt_dets == 0) {
    r.idfp = static_cast<double>(d.tr_dets);
    return r;
  }
  const size_t G = static_cast<size_t>(d.gt_ids), D = static_cast<size_t>(d.tr_ids), N = G + D;
  Matrix potential = zeros(G, D);
  std::vector<double> gt_count(G, 0), tr_count(D, 0);
  for (const Frame& f : d.frames) {
    for (size_t i = 0; i < f.gt.size(); ++i)
      for (size_t j = 0; j < f.tr.size(); ++j)
        if (f.sim[i][j] >= kThreshold) potential[static_cast<size_t>(f.gt[i])][static_cast<size_t>(f.tr[j])] += 1;
    for (int g : f.gt) gt_count[static_cast<size_t>(g)] += 1;
    for (int t : f.tr) tr_count[static_cast<size_t>(t)] += 1;
  }
  Matrix fp = zeros(N, N), fn = zeros(N, N);
  for (size_t i = G; i < N; ++i)
    for (size_t j = 0; j < D; ++j) fp[i][j] = 1e10;
  for (size_t i = 0; i < G; ++i)
    for (size_t j = D; j < N; ++j) fn[i][j] = 1e10;
  for (size_t g = 0; g < G; ++g) {
    for (size_t j = 0; j < D; ++j) fn[g][j] = gt_count[g];
    fn[g][D + g] = gt_count[g];
  }
  for (size_t t = 0; t < D; ++t) {
    for (size_t i = 0; i < G; ++i) fp[i][t] = tr_count[t];
    fp[t + G][t] = tr_count[t];
  }
  for (size_t g = 0; g < G; ++g)
    for (size_t t = 0; t < D; ++t) fn[g][t] -= potential[g][t], fp[g][t] -= potential[g][t];
  Matrix cost = zeros(N, N);
  for (size_t i = 0; i < N; ++i)
    for (size_t j = 0; j < N; ++j) cost[i][j] = fn[i][j] + fp[i][j];
  double sfn = 0, sfp = 0, total = 0;
  for (const auto& [i, j] : min_cost_assignment(cost))
    sfn += fn[static_cast<size_t>(i)][static_cast<size_t>(j)], sfp += fp[static_cast<size_t>(i)][static_cast<size_t>(j)];
  for (double c : gt_count) total += c;
  r.idfn = sfn, r.idfp = sfp, r.idtp = total - sfn;
  return r;
}

}  // namespace

TrackingResult evaluate_tracking(const std::vector<TrackingSequence>& sequences, TrackSimilarity similarity) {
  TrackingResult out;
  Hota h;
  std::array<double, kHotaAlphas> assa_w{}, assre_w{}, asspr_w{}, loca_w{};
  Clear c;
  Identity id;
  for (const auto& s : sequences) {
    const Sequence d = preprocess(s, similarity);
    out.gt_dets += d.gt_dets, out.tracker_dets += d.tr_dets, out.gt_tracks += d.gt_ids, out.tracker_tracks += d.tr_ids;
    const Hota hs = hota_sequence(d);
    for (size_t a = 0; a < kHotaAlphas; ++a) {
      h.tp[a] += hs.tp[a], h.fn[a] += hs.fn[a], h.fp[a] += hs.fp[a];
      assa_w[a] += hs.assa[a] * hs.tp[a], assre_w[a] += hs.assre[a] * hs.tp[a], asspr_w[a] += hs.asspr[a] * hs.tp[a];
      loca_w[a] += hs.loca[a] * hs.tp[a];
    }
    const Clear cs = clear_sequence(d);
    c.tp += cs.tp, c.fn += cs.fn, c.fp += cs.fp, c.idsw += cs.idsw, c.mt += cs.mt, c.pt += cs.pt, c.ml += cs.ml;
    c.frag += cs.frag, c.motp_sum += cs.motp_sum;
    const Identity is = identity_sequence(d);
    id.idtp += is.idtp, id.idfn += is.idfn, id.idfp += is.idfp;
  }
  for (size_t a = 0; a < kHotaAlphas; ++a) {
    const double tp = h.tp[a];
    const double assa = assa_w[a] / std::max(1.0, tp), assre = assre_w[a] / std::max(1.0, tp),
                 asspr = asspr_w[a] / std::max(1.0, tp);
    const double loca = std::max(1e-10, loca_w[a]) / std::max(1e-10, tp);
    const double detre = tp / std::max(1.0, tp + h.fn[a]), detpr = tp / std::max(1.0, tp + h.fp[a]);
    const double deta = tp / std::max(1.0, tp + h.fn[a] + h.fp[a]);
    out.hota_alpha[a] = std::sqrt(deta * assa);
    out.hota += out.hota_alpha[a] / kHotaAlphas, out.deta += deta / kHotaAlphas, out.assa += assa / kHotaAlphas;
    out.detre += detre / kHotaAlphas, out.detpr += detpr / kHotaAlphas, out.assre += assre / kHotaAlphas;
    out.asspr += asspr / kHotaAlphas, out.loca += loca / kHotaAlphas;
  }
  const double denom = std::max(1.0, c.tp + c.fn);
  out.mota = (c.tp - c.fp - c.idsw) / denom;
  out.moda = (c.tp - c.fp) / denom;
  out.motp = c.motp_sum / std::max(1.0, c.tp);
  out.clr_recall = c.tp / denom;
  out.clr_precision = c.tp / std::max(1.0, c.tp + c.fp);
  out.clr_tp = std::lround(c.tp), out.clr_fn = std::lround(c.fn), out.clr_fp = std::lround(c.fp);
  out.idsw = std::lround(c.idsw), out.mt = std::lround(c.mt), out.pt = std::lround(c.pt), out.ml = std::lround(c.ml);
  out.frag = std::lround(c.frag);
  out.idr = id.idtp / std::max(1.0, id.idtp + id.idfn);
  out.idp = id.idtp / std::max(1.0, id.idtp + id.idfp);
  out.idf1 = id.idtp / std::max(1.0, id.idtp + 0.5 * id.idfp + 0.5 * id.idfn);
  out.idtp = std::lround(id.idtp), out.idfn = std::lround(id.idfn), out.idfp = std::lround(id.idfp);
  return out;
}

}  // namespace snvc::eval
