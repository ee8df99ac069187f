// detect/cascade_policy: the blend and the rescoring on boxes whose results follow from the formulas of
// cascade_policy.hpp by hand, and the strict reading of policy files. tests/python/test_cascade_policy.py checks
// tools/cascade_policy.py (the calibration) on the same cases.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>

#include "common/error_of.hpp"
#include "snvc/detect/cascade_policy.hpp"

using namespace snvc;
namespace fs = std::filesystem;

namespace {

kitti::Object box(double x, double z, double ry, double score) {
  kitti::Object o;
  o.type = "Car";
  o.h = 1.5, o.w = 1.6, o.l = 3.9, o.y = 1.6;
  o.x = x, o.z = z, o.ry = ry, o.score = score;
  return o;
}

detect::CascadePolicy policy(double score_below, double depth_beyond, double wc, double wu, double tau) {
  detect::CascadePolicy p = detect::CascadePolicy::take_v(detect::RefineBudget::parse("top:6"));
  p.score_below = score_below, p.depth_beyond = depth_beyond, p.blend_certain = wc, p.blend_uncertain = wu;
  p.rescore_tau = tau;
  return p;
}

std::string write(const std::string& name, const std::string& text) {
  const fs::path p = fs::temp_directory_path() / ("snvc_policy_" + name + ".json");
  std::ofstream(p) << text;
  return p.string();
}

const char* kValid =
    R"({"format": "snvc-cascade-policy", "version": 1, "budget": "top:6", "score_below": 0.4,
        "depth_beyond": 20, "blend_certain": 0, "blend_uncertain": 0.5, "rescore_tau": 0.2,
        "calibration": {"frames": 323, "table": {"M alone": {"3d": {"moderate": 31.4}}}}, "v_sha256": "ab"})";

}  // namespace

TEST(CascadePolicy, TakeVIsVsBox) {
  const auto m = box(1.0, 10.0, 0.5, 0.8), v = box(1.2, 10.4, 0.6, 0.8);
  const auto o = detect::CascadePolicy::take_v(detect::RefineBudget::parse("all")).apply(m, v);
  EXPECT_DOUBLE_EQ(o.x, 1.2);
  EXPECT_DOUBLE_EQ(o.z, 10.4);
  EXPECT_DOUBLE_EQ(o.ry, 0.6);
  EXPECT_DOUBLE_EQ(*o.score, 0.8);
  EXPECT_NEAR(o.alpha, 0.6 - std::atan2(1.2, 10.4), 1e-12);  // alpha = ry - atan2(x, z)
}

TEST(CascadePolicy, BlendByScoreAndDepth) {
  const auto p = policy(0.4, 20.0, 0.0, 0.5, 0.0);
  // certain (score 0.8 >= 0.4, z 10 <= 20): M's box
  auto o = p.apply(box(1.0, 10.0, 0.5, 0.8), box(1.2, 10.4, 0.7, 0.8));
  EXPECT_DOUBLE_EQ(o.x, 1.0);
  EXPECT_DOUBLE_EQ(o.z, 10.0);
  EXPECT_DOUBLE_EQ(o.ry, 0.5);
  // uncertain by score: half of V's move
  o = p.apply(box(1.0, 10.0, 0.5, 0.3), box(1.2, 10.4, 0.7, 0.3));
  EXPECT_DOUBLE_EQ(o.x, 1.1);
  EXPECT_DOUBLE_EQ(o.z, 10.2);
  EXPECT_NEAR(o.ry, 0.6, 1e-15);
  // uncertain by depth
  o = p.apply(box(1.0, 25.0, 0.5, 0.9), box(1.2, 26.0, 0.5, 0.9));
  EXPECT_DOUBLE_EQ(o.z, 25.5);
  EXPECT_DOUBLE_EQ(*o.score, 0.9);  // tau 0: the score is kept
}

TEST(CascadePolicy, RotationBlendsAcrossPi) {
  // M at pi - 0.1, V at -pi + 0.1: V turned by +0.2 rad through pi, so half of it lands on pi, not on 0.
  const auto o = policy(0, 1e9, 0.5, 0.5, 0).apply(box(0, 10, std::numbers::pi - 0.1, 0.5),
                                                    box(0, 10, -std::numbers::pi + 0.1, 0.5));
  EXPECT_NEAR(std::abs(o.ry), std::numbers::pi, 1e-12);
}

TEST(CascadePolicy, RescoreByDisagreement) {
  const auto p = policy(0, 1e9, 1.0, 1.0, 0.2);
  // V moved the centre by (0.12, 0.16): d = 0.2 m = tau, so the score is multiplied by exp(-1)
  const auto o = p.apply(box(1.0, 10.0, 0.5, 0.6), box(1.12, 10.16, 0.5, 0.6));
  EXPECT_NEAR(*o.score, 0.6 * std::exp(-1.0), 1e-12);
  const auto same = p.apply(box(1.0, 10.0, 0.5, 0.6), box(1.0, 10.0, 0.9, 0.6));  // a turn alone costs nothing
  EXPECT_DOUBLE_EQ(*same.score, 0.6);
}

TEST(CascadePolicy, ReadsAValidFile) {
  const auto p = detect::CascadePolicy::read(write("valid", kValid));
  EXPECT_EQ(p.budget.str(), "top 6");
  EXPECT_DOUBLE_EQ(p.score_below, 0.4);
  EXPECT_DOUBLE_EQ(p.depth_beyond, 20);
  EXPECT_DOUBLE_EQ(p.blend_certain, 0);
  EXPECT_DOUBLE_EQ(p.blend_uncertain, 0.5);
  EXPECT_DOUBLE_EQ(p.rescore_tau, 0.2);
  EXPECT_DOUBLE_EQ(p.hidden_score, 1.0);  // optional: scores of hidden boxes kept
  std::string with_hidden = kValid;
  with_hidden.replace(with_hidden.find(R"("rescore_tau": 0.2,)"), 19, R"("rescore_tau": 0.2, "hidden_score": 0.5,)");
  const auto h = detect::CascadePolicy::read(write("hidden", with_hidden));
  EXPECT_DOUBLE_EQ(h.hidden_score, 0.5);
  EXPECT_NE(h.str().find("hidden boxes' score x 0.5"), std::string::npos) << h.str();
  EXPECT_EQ(p.str().find("hidden"), std::string::npos);
}

TEST(CascadePolicy, RejectsBadFiles) {
  auto err = [](const std::string& name, const std::string& text) {
    return test::error_of([&] { detect::CascadePolicy::read(write(name, text)); });
  };
  auto edit = [](const std::string& from, const std::string& to) {
    std::string s = kValid;
    s.replace(s.find(from), from.size(), to);
    return s;
  };
  EXPECT_NE(err("missing", edit(R"("rescore_tau": 0.2,)", "")).find("lacks \"rescore_tau\""), std::string::npos);
  EXPECT_NE(err("unknown", edit(R"("version": 1,)", R"("version": 1, "blend": 1,)")).find("unknown key \"blend\""),
            std::string::npos);
  EXPECT_NE(err("range", edit(R"("blend_uncertain": 0.5)", R"("blend_uncertain": 1.5)")).find("not in [0, 1]"),
            std::string::npos);
  EXPECT_NE(err("tau", edit(R"("rescore_tau": 0.2)", R"("rescore_tau": -1)")).find("rescore_tau"), std::string::npos);
  EXPECT_NE(err("hidden", edit(R"("rescore_tau": 0.2)", R"("rescore_tau": 0.2, "hidden_score": 1.5)"))
                .find("\"hidden_score\" is not in [0, 1]"),
            std::string::npos);
  EXPECT_NE(err("format", edit("snvc-cascade-policy", "something")).find("not \"snvc-cascade-policy\""),
            std::string::npos);
  EXPECT_NE(err("version", edit(R"("version": 1)", R"("version": 2)")).find("version 2"), std::string::npos);
  EXPECT_NE(err("budget", edit("top:6", "top:0")).find("\"budget\""), std::string::npos);
  EXPECT_NE(err("type", edit(R"("score_below": 0.4)", R"("score_below": "0.4")")).find("score_below"),
            std::string::npos);
  EXPECT_NE(err("json", "{").find("not valid JSON"), std::string::npos);
  EXPECT_NE(test::error_of([] { detect::CascadePolicy::read(fs::temp_directory_path().string()); })
                .find("not a regular file"),
            std::string::npos);
  EXPECT_NE(test::error_of([] { detect::CascadePolicy::read("/nonexistent/policy.json"); }).find("not found"),
            std::string::npos);
}

TEST(CascadePolicy, NeedsVOnlyWhereItsResultCounts) {
  const auto p = policy(0.4, 15.0, 0.0, 1.0, 0.0);
  EXPECT_FALSE(p.needs_v(box(1, 10, 0, 0.8)));  // certain, blend 0, no rescoring: V's box would be discarded
  EXPECT_TRUE(p.needs_v(box(1, 20, 0, 0.8)));   // beyond 15 m
  EXPECT_TRUE(p.needs_v(box(1, 10, 0, 0.3)));   // below score 0.4
  EXPECT_TRUE(policy(0.4, 15.0, 0.0, 1.0, 0.2).needs_v(box(1, 10, 0, 0.8)));  // rescoring reads V's move
  auto h = p;
  h.hidden_score = 0.5;
  EXPECT_TRUE(h.needs_v(box(1, 10, 0, 0.8)));  // whether the box is hidden is V's to say
}
