// snvc eval --tracking's metrics against TrackEval (the reference implementation of HOTA / CLEAR / Identity): its
// numbers on a hand-made world (tests/eval/fixtures/tracking, written by tools/make_tracking_fixtures.py with
// TrackEval 1.3.0) are reproduced; and the assignment solver against brute force.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numeric>
#include <random>

#include "common/error_of.hpp"
#include "snvc/eval/assignment.hpp"
#include "snvc/eval/tracking_eval.hpp"

using namespace snvc::eval;
using test::error_of;

namespace {

const std::string kFix = std::string(SNVC_SOURCE_DIR) + "/tests/eval/fixtures/tracking";

double brute_force_min(const std::vector<std::vector<double>>& c) {
  const size_t n = c.size(), m = c[0].size();
  const bool flip = n > m;
  const size_t a = flip ? m : n, b = flip ? n : m;
  std::vector<int> cols(b);
  std::iota(cols.begin(), cols.end(), 0);
  double best = 1e300;
  do {  // the first a entries of each permutation of b columns
    double s = 0;
    for (size_t i = 0; i < a; ++i) s += flip ? c[static_cast<size_t>(cols[i])][i] : c[i][static_cast<size_t>(cols[i])];
    best = std::min(best, s);
  } while (std::next_permutation(cols.begin(), cols.end()));
  return best;
}

}  // namespace

TEST(TrackingAssignment, MatchesBruteForceOnRandomRectangularMatrices) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-5, 5);
  for (int trial = 0; trial < 300; ++trial) {
    const size_t n = 1 + rng() % 5, m = 1 + rng() % 5;
    std::vector<std::vector<double>> c(n, std::vector<double>(m));
    for (auto& r : c)
      for (auto& v : r) v = trial % 3 == 0 ? std::round(u(rng)) : u(rng);  // integers: ties
    const auto p = min_cost_assignment(c);
    ASSERT_EQ(p.size(), std::min(n, m));
    std::vector<char> row(n, 0), col(m, 0);
    double s = 0;
    for (const auto& [i, j] : p) {
      EXPECT_FALSE(row[static_cast<size_t>(i)]++);
      EXPECT_FALSE(col[static_cast<size_t>(j)]++);
      s += c[static_cast<size_t>(i)][static_cast<size_t>(j)];
    }
    EXPECT_NEAR(s, brute_force_min(c), 1e-9) << "trial " << trial;
  }
  EXPECT_TRUE(min_cost_assignment({}).empty());
  EXPECT_NE(error_of([] { min_cost_assignment({{1, 2}, {3}}); }).find("rows of different lengths"), std::string::npos);
}

TEST(TrackingEval, ReproducesTrackEvalOnTheFixture) {
  std::ifstream f(kFix + "/expected.json");
  ASSERT_TRUE(f) << "missing " << kFix << "/expected.json";
  const nlohmann::json expected = nlohmann::json::parse(f)["trackers"];
  ASSERT_EQ(expected.size(), 3u);
  for (const auto& [tracker, e] : expected.items()) {
    const auto seqs = load_tracking(kFix + "/gt/label_02", kFix + "/trackers/" + tracker + "/data",
                                    kFix + "/gt/evaluate_tracking.seqmap.training");
    ASSERT_EQ(seqs.size(), 4u);
    const TrackingResult r = evaluate_tracking(seqs);
    const std::pair<const char*, double> got[] = {
        {"HOTA", r.hota},     {"DetA", r.deta},      {"AssA", r.assa},          {"DetRe", r.detre},
        {"DetPr", r.detpr},   {"AssRe", r.assre},    {"AssPr", r.asspr},        {"LocA", r.loca},
        {"MOTA", r.mota},     {"MOTP", r.motp},      {"MODA", r.moda},          {"CLR_Re", r.clr_recall},
        {"CLR_Pr", r.clr_precision}, {"IDSW", double(r.idsw)}, {"MT", double(r.mt)}, {"PT", double(r.pt)},
        {"ML", double(r.ml)}, {"Frag", double(r.frag)}, {"CLR_TP", double(r.clr_tp)}, {"CLR_FN", double(r.clr_fn)},
        {"CLR_FP", double(r.clr_fp)}, {"IDF1", r.idf1}, {"IDR", r.idr},         {"IDP", r.idp},
        {"IDTP", double(r.idtp)}, {"IDFN", double(r.idfn)}, {"IDFP", double(r.idfp)}};
    for (const auto& [k, v] : got) {
      ASSERT_TRUE(e.contains(k)) << k;
      // Both sides are float64 sums of the same terms in a different order: 1e-12.
      EXPECT_NEAR(v, e[k].get<double>(), 1e-12) << tracker << " " << k;
    }
  }
}

TEST(TrackingEval, ThreeDimensionalSimilarityAndErrors) {
  auto seqs = load_tracking(kFix + "/gt/label_02", kFix + "/trackers/perfect/data",
                            kFix + "/gt/evaluate_tracking.seqmap.training");
  // The fixture's rows share one 3D box; give each track its own place (6 m apart across), the same in both files.
  auto place = [](std::vector<snvc::kitti::TrackedObject>& rows, double dz) {
    for (auto& r : rows) r.object.x = 6.0 * r.track_id, r.object.z = 20 + 0.1 * r.frame + dz;
  };
  for (auto& s : seqs) place(s.gt, 0), place(s.tracker, 0);
  EXPECT_DOUBLE_EQ(evaluate_tracking(seqs, TrackSimilarity::kBox3d).hota, 1.0);
  // Every tracker box 0.3 m further away: 2D unchanged; in 3D (1.6 x 3.9 m, ry 0.5) about 0.68 IoU, above CLEAR's
  // 0.5, so everything matches with MOTP < 1; 3 m further: no 3D match at all.
  for (auto& s : seqs) place(s.tracker, 0.3);
  const TrackingResult near = evaluate_tracking(seqs, TrackSimilarity::kBox3d);
  EXPECT_DOUBLE_EQ(evaluate_tracking(seqs, TrackSimilarity::kBox2d).mota, 1.0);
  EXPECT_DOUBLE_EQ(near.mota, 1.0);
  EXPECT_LT(near.motp, 0.8);
  EXPECT_GT(near.motp, 0.5);
  EXPECT_LT(near.hota, 0.8);
  for (auto& s : seqs) place(s.tracker, 3.0);
  const TrackingResult far = evaluate_tracking(seqs, TrackSimilarity::kBox3d);
  EXPECT_EQ(far.clr_tp, 0);
  EXPECT_DOUBLE_EQ(far.hota, 0.0);
  // A sequence not in the seqmap, a missing tracker file, a row beyond the sequence's frames.
  EXPECT_NE(error_of([&] {
              load_tracking(kFix + "/gt/label_02", kFix + "/trackers/perfect/data",
                            kFix + "/gt/evaluate_tracking.seqmap.training", {"0009"});
            }).find("sequence 0009 is not in the seqmap"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              load_tracking(kFix + "/gt/label_02", kFix + "/trackers", kFix + "/gt/evaluate_tracking.seqmap.training");
            }).find("tracker output of sequence 0000 not found"),
            std::string::npos);
  TrackingSequence s = seqs[0];
  s.frames = 3;
  EXPECT_NE(error_of([&] { evaluate_tracking({s}); }).find("but the sequence has 3 frames"), std::string::npos);
  s = seqs[0];
  s.tracker.push_back(s.tracker.front());
  EXPECT_NE(error_of([&] { evaluate_tracking({s}); }).find("tracker track id twice"), std::string::npos);
}
