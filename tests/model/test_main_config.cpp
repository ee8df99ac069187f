// The main-scale network's config (include/snvc/model/main_config.hpp): presets against the spec's numbers
// (docs/spec/main_scale.md §1, §4, §5, §6, §12), JSON round trip, and errors that name the broken constraint.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "snvc/error.hpp"
#include "snvc/model/main_config.hpp"

using namespace snvc;
using model::MainConfig;

TEST(MainConfig, PresetsMatchTheSpec) {
  const MainConfig d = MainConfig::preset_named("D");
  EXPECT_EQ(d.grid_zyx(), (std::array<int, 3>{192, 20, 304}));  // §6
  EXPECT_EQ(d.coarse_planes(), 48);
  EXPECT_NEAR(d.coarse_depth(0), 40.0, 1e-12);  // §4: z_k = 40.0 - 0.8 k
  EXPECT_NEAR(d.coarse_depth(47), 2.4, 1e-12);
  EXPECT_NEAR(d.depth_label(0), 40.2, 1e-12);  // §5: d_j = 40.2 - 0.2 j
  EXPECT_NEAR(d.depth_label(191), 2.0, 1e-12);
  EXPECT_EQ(d.spp_concat(), 512);
  EXPECT_EQ(d.gv_channels(), 97);
  EXPECT_EQ(d.bev_channels(), 320);
  EXPECT_NEAR(d.voxel_x(0), -30.3, 1e-12);
  EXPECT_NEAR(d.voxel_y(0), 2.9, 1e-12);  // index 0 is the lowest slice (y down)
  EXPECT_NEAR(d.voxel_z(0), 40.3, 1e-12);  // index 0 is far
  EXPECT_EQ(d.norm_groups(192), 32);
  const MainConfig s = MainConfig::preset_named("S");  // §12.1
  EXPECT_EQ(s.grid_zyx(), (std::array<int, 3>{288, 20, 304}));
  EXPECT_EQ(s.coarse_planes(), 72);
  EXPECT_NEAR(s.coarse_depth(0), 59.2, 1e-12);
  EXPECT_NEAR(s.depth_label(0), 59.4, 1e-12);
  const MainConfig t = MainConfig::preset_named("tiny");  // §12.2 R-tiny
  EXPECT_EQ(t.grid_zyx(), (std::array<int, 3>{64, 8, 64}));
  EXPECT_EQ(t.coarse_planes(), 16);
  EXPECT_EQ(t.gv_channels(), 49);
  EXPECT_EQ(t.bev_channels(), 64);
  EXPECT_EQ(t.feat_h(), 32);
  EXPECT_EQ(t.feat_w(), 104);
  EXPECT_EQ(t.norm_groups(16), 16);  // gcd(16, 32): narrow widths
  EXPECT_THROW(MainConfig::preset_named("paper"), Error);
}

TEST(MainConfig, JsonRoundTrip) {
  for (const char* name : {"D", "S", "tiny"}) {
    const MainConfig c = MainConfig::preset_named(name);
    const MainConfig r = MainConfig::from_json(c.to_json(), "test");
    EXPECT_EQ(r.to_json(), c.to_json()) << name;
    EXPECT_EQ(model::model_kind(c.to_json(), "test"), "snvc-m");
  }
}

TEST(MainConfig, ErrorsNameTheProblem) {
  auto json_of = [](const MainConfig& c) { return nlohmann::json::parse(c.to_json()); };
  auto expect_error = [](const std::string& text, const std::string& needle) {
    try {
      MainConfig::from_json(text, "cfg.json");
      ADD_FAILURE() << "no error for " << needle;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("cfg.json"), std::string::npos) << e.what();
    }
  };
  const MainConfig t = MainConfig::preset_named("tiny");
  auto j = json_of(t);
  j.erase("voxel");
  expect_error(j.dump(), "\"voxel\"");
  j = json_of(t);
  j["model"] = "snvc-va";
  expect_error(j.dump(), "expected \"snvc-m\"");
  j = json_of(t);
  j["stem"] = "sixteen";
  expect_error(j.dump(), "\"stem\" needs an integer, found \"sixteen\"");
  j = json_of(t);
  j["grid_x"] = {-16.0, 15.5};  // 63 voxels of 0.5 m: not divisible by 4
  expect_error(j.dump(), "divisible by 4");
  j = json_of(t);
  j["grid_x"] = {-16.0, 15.8};  // not a whole number of voxels
  expect_error(j.dump(), "whole number");
  j = json_of(t);
  j["spp_kernels"] = {64, 16, 8, 4};  // the stride-4 map is 32 rows high
  expect_error(j.dump(), "spp_kernels[0]");
  j = json_of(t);
  j["anchor_y"] = {0.8, 0.9};
  expect_error(j.dump(), "num_classes");
  j = json_of(t);
  j["depth_planes"] = 60;  // 15 coarse planes
  expect_error(j.dump(), "divisible by 4");
  expect_error("{not json", "not valid JSON");
  EXPECT_THROW(model::model_kind("{\"model\": \"other\"}", "x"), Error);
  EXPECT_EQ(model::model_kind("{\"model\": \"snvc-va\"}", "x"), "snvc-va");
}
