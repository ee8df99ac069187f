#include "snvc/detect/postprocess.hpp"

#include "snvc/geometry/angles.hpp"
#include "snvc/geometry/image_box.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "snvc/eval/box_overlap.hpp"

namespace snvc::detect {

namespace {

kitti::Object to_object(const Candidate& c) {
  kitti::Object o;
  o.h = c.h, o.w = c.w, o.l = c.l, o.x = c.x, o.y = c.y, o.z = c.z, o.ry = c.ry;
  o.score = c.score;
  return o;
}

}  // namespace

std::vector<Candidate> decode_candidates(const model::MainConfig& cfg, const float* bbox_cls, const float* bbox_reg) {
  const auto g = cfg.grid_zyx();
  const int64_t Z = g[0], X = g[2], A = cfg.num_headings, K = cfg.num_classes, plane = Z * X;
  const double logit_min = std::log(cfg.score_threshold / (1 - cfg.score_threshold));
  struct Hit {
    float logit;
    int64_t index;
  };
  std::vector<Hit> hits;
  for (int64_t i = 0; i < Z; ++i)
    for (int64_t j = 0; j < X; ++j)
      for (int64_t a = 0; a < A; ++a)
        for (int64_t c = 0; c < K; ++c) {
          const float v = bbox_cls[(a * K + c) * plane + i * X + j];
          if (v > logit_min) hits.push_back({v, ((i * X + j) * A + a) * K + c});
        }
  // sigmoid is monotonic: order by logit.
  std::stable_sort(hits.begin(), hits.end(), [](const Hit& p, const Hit& q) { return p.logit > q.logit; });
  if (static_cast<int>(hits.size()) > cfg.pre_nms_top) hits.resize(static_cast<size_t>(cfg.pre_nms_top));
  std::vector<Candidate> out;
  out.reserve(hits.size());
  const int64_t T = 6 + A;
  for (const Hit& h : hits) {
    Candidate cd;
    cd.index = h.index;
    const int64_t c = h.index % K, a = h.index / K % A, j = h.index / (K * A) % X, i = h.index / (K * A * X);
    cd.cls = static_cast<int>(c);
    cd.score = 1.0 / (1.0 + std::exp(-static_cast<double>(h.logit)));
    auto reg = [&](int64_t t) { return static_cast<double>(bbox_reg[(c * T + t) * plane + i * X + j]); };
    const auto& s = cfg.anchor_sizes[static_cast<size_t>(c)];
    cd.h = s[0] * std::exp(reg(3));
    cd.w = s[1] * std::exp(reg(4));
    cd.l = s[2] * std::exp(reg(5));
    cd.x = cfg.voxel_x(static_cast<int>(j)) + reg(0);
    cd.z = cfg.voxel_z(static_cast<int>(i)) + reg(2);
    cd.y = cfg.anchor_y[static_cast<size_t>(c)] + reg(1) + cd.h / 2;
    cd.ry = geometry::wrap_pi(2 * M_PI * static_cast<double>(a) / static_cast<double>(A) +
                    M_PI / static_cast<double>(A) * std::tanh(reg(6 + a)));
    out.push_back(cd);
  }
  return out;
}

std::vector<size_t> rotated_nms(const std::vector<Candidate>& c, double threshold) {
  std::vector<size_t> order(c.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](size_t p, size_t q) { return c[p].score > c[q].score; });
  std::vector<size_t> kept;
  std::vector<kitti::Object> kept_obj;
  for (size_t idx : order) {
    const kitti::Object o = to_object(c[idx]);
    bool drop = false;
    for (size_t k = 0; k < kept.size() && !drop; ++k) {
      const Candidate& q = c[kept[k]];
      if (q.cls != c[idx].cls) continue;
      // Cheap pre-test: centres farther apart than the two half-diagonals cannot overlap.
      const double reach = 0.5 * (std::hypot(o.l, o.w) + std::hypot(q.l, q.w));
      if (std::hypot(o.x - q.x, o.z - q.z) > reach) continue;
      drop = eval::bev_overlap(o, kept_obj[k]) > threshold;
    }
    if (!drop) kept.push_back(idx), kept_obj.push_back(o);
  }
  return kept;
}

std::vector<kitti::Object> postprocess(const model::MainConfig& cfg, const float* bbox_cls, const float* bbox_reg,
                                       const Eigen::Matrix<double, 3, 4>& P2, int width, int height) {
  const std::vector<Candidate> cand = decode_candidates(cfg, bbox_cls, bbox_reg);
  std::vector<size_t> kept = rotated_nms(cand, cfg.nms_threshold);
  double min_score = cfg.score_threshold;
  if (static_cast<int>(kept.size()) > cfg.max_boxes)
    min_score = std::max(min_score, cand[kept[static_cast<size_t>(cfg.max_boxes - 1)]].score);
  std::vector<kitti::Object> out;
  for (size_t idx : kept) {
    const Candidate& c = cand[idx];
    if (c.score < min_score) continue;
    kitti::Object o = to_object(c);
    o.type = cfg.class_names[static_cast<size_t>(c.cls)];
    o.truncated = -1, o.occluded = -1;
    o.alpha = geometry::alpha_of(c.x, c.z, c.ry);
    o.box2d = geometry::image_box(o, P2, width, height).box;
    out.push_back(o);
  }
  return out;
}

}  // namespace snvc::detect
