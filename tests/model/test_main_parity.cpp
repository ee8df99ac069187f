// The engine's main-scale network M against the PyTorch reference (tools/snvc_ref/main_model.py), stage by stage,
// and the host post-processing against tools/snvc_ref/main_postprocess.py, on fixtures written by
// tools/make_main_fixtures.py (random weights and norm affines, the bundled sample frame, fixed seeds).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "common/vk_test.hpp"
#include <opencv2/imgcodecs.hpp>

#include "snvc/detect/frame_input.hpp"
#include "snvc/detect/postprocess.hpp"
#include "snvc/kitti/calib.hpp"
#include "snvc/model/main_config.hpp"
#include "snvc/model/main_net.hpp"
#include "snvc/model/safetensors.hpp"

using namespace snvc;

namespace {

std::string fixture_dir() {
  if (const char* d = std::getenv("SNVC_FIXTURE_DIR")) return d;
  return std::string(SNVC_SOURCE_DIR) + "/tests/main/fixtures";
}

// Channels [c0, c0 + c) of an [N, C, ...] tensor.
std::vector<float> channels(const std::vector<float>& t, const vk::Shape& s, int64_t c0, int64_t c) {
  const int64_t inner = vk::numel(s) / (s[0] * s[1]);
  std::vector<float> out;
  for (int64_t n = 0; n < s[0]; ++n)
    out.insert(out.end(), t.begin() + (n * s[1] + c0) * inner, t.begin() + (n * s[1] + c0 + c) * inner);
  return out;
}

void check_case(const std::string& name) {
  const std::string dir = fixture_dir();
  const std::string wpath = dir + "/" + name + ".weights.safetensors", spath = dir + "/" + name + ".stages.safetensors";
  ASSERT_TRUE(std::filesystem::exists(wpath) && std::filesystem::exists(spath))
      << "missing fixture " << wpath << " (generate with: /usr/bin/python3 tools/make_main_fixtures.py)";
  auto weights = model::SafeTensors::read(wpath);
  auto st = model::SafeTensors::read(spath);
  const auto cfg = model::MainConfig::from_json(weights.metadata().at("snvc_config"), wpath);
  ASSERT_EQ(st.info("left").shape[0], 1) << "the fixtures are batch 1";

  // Geometry: the engine computes the plane shifts and the world grid from P2 itself.
  const auto p2v = st.floats("P2");
  Eigen::Matrix<double, 3, 4> P2;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) P2(r, c) = p2v[static_cast<size_t>(r * 4 + c)];
  const double fub = st.floats("fub")[0];
  const auto geo = model::main_geometry(cfg, P2, fub);
  {
    const auto grid = st.floats("grid"), v3 = st.floats("valid3");
    ASSERT_EQ(geo.grid3.size(), grid.size());
    size_t valid = 0, mismatched = 0;
    double worst = 0;
    for (size_t p = 0; p < v3.size(); ++p) {
      const bool mine = geo.grid3[p * 3] > -1.5f;
      if (mine != (v3[p] > 0.5f)) {
        // Float rounding can flip a point that lies on the frustum's edge: allow it only there.
        bool edge = false;
        for (int k = 0; k < 3; ++k) edge |= std::abs(std::abs(grid[p * 3 + k]) - 1.0f) < 1e-5f;
        mismatched += !edge;
        continue;
      }
      if (!mine) continue;
      ++valid;
      for (int k = 0; k < 3; ++k) worst = std::max(worst, std::abs(static_cast<double>(geo.grid3[p * 3 + k]) - grid[p * 3 + k]));
    }
    EXPECT_EQ(mismatched, 0u);
    EXPECT_GT(valid, v3.size() / 10) << "the fixture's grid should mostly be in view";
    EXPECT_LE(worst, 1e-5) << "normalised grid coordinates";
  }

  auto& ctx = test::context();
  model::MainNetOptions opt;
  opt.keep_stages = true;
  model::MainNet net(ctx, cfg, weights, 1, opt);
  const auto left = st.floats("left"), right = st.floats("right");
  net.run(left, right, {geo});
  const auto t0 = std::chrono::steady_clock::now();
  net.run(left, right, {geo});  // a replay of the recorded command buffer (time printed, not asserted)
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::printf("[ %s ] %.1f ms per frame (replay), %.2f GMAC, activations %.1f MiB (%.1f MiB without reuse)\n",
              name.c_str(), ms, net.macs() * 1e-9, net.arena_bytes() / 1048576.0,
              net.unshared_activation_bytes() / 1048576.0);
  // fp32 through ~60-100 layers, GroupNorm statistics and resampling in another order than PyTorch's: 1e-4
  // relative norm error (the bound of the issue).
  auto expect_close = [&](const std::string& stage, const std::vector<float>& mine, const std::vector<float>& ref) {
    const double err = test::rel_err(mine, ref);
    std::printf("[ %s ] %-18s rel err %.2e\n", name.c_str(), stage.c_str(), err);
    EXPECT_LE(err, 1e-4) << name << " stage " << stage;
  };
  for (const char* s : {"feat_stereo_left", "feat_stereo_right", "feat_sem", "psv0", "cost", "depth_prob", "depth",
                        "gv", "bev", "bbox_cls", "bbox_reg"}) {
    SCOPED_TRACE(name + " stage " + s);
    ASSERT_EQ(net.stage_shape(s), st.info(s).shape);
    expect_close(s, net.read(s), st.floats(s));
  }
  const auto gv_raw = st.floats("gv_raw");
  const vk::Shape gs = st.info("gv_raw").shape;
  expect_close("gv_raw[stereo,cost]", net.read("gv_stereo"), channels(gv_raw, gs, 0, cfg.res_dim + 1));
  expect_close("gv_raw[image]", net.read("gv_image_gated"), channels(gv_raw, gs, cfg.res_dim + 1, cfg.sem_width));

  // Post-processing from the engine's head outputs against the reference's boxes.
  const auto hw = st.floats("orig_hw");
  // The original image's P2 from the network's: undo the crop (row 1 += y0 * row 2), then the scale.
  Eigen::Matrix<double, 3, 4> P2o = P2;
  P2o.row(1) += st.floats("crop_y0")[0] * P2o.row(2);
  P2o.row(0) /= cfg.image_scale;
  P2o.row(1) /= cfg.image_scale;
  const auto cls = net.read("bbox_cls"), reg = net.read("bbox_reg");
  const auto boxes = detect::postprocess(cfg, cls.data(), reg.data(), P2o, static_cast<int>(hw[1]), static_cast<int>(hw[0]));
  const auto ref = st.floats("boxes"), ref2d = st.floats("boxes2d");
  ASSERT_EQ(boxes.size() * 9, ref.size()) << name << ": box count";
  EXPECT_GE(boxes.size(), 2u) << "the fixture should exercise NMS with several boxes";
  for (size_t b = 0; b < boxes.size(); ++b) {
    const auto& o = boxes[b];
    const float* r = ref.data() + b * 9;
    SCOPED_TRACE(name + " box " + std::to_string(b));
    EXPECT_EQ(o.type, cfg.class_names[static_cast<size_t>(r[0])]);
    const double mine[8] = {*o.score, o.h, o.w, o.l, o.x, o.y, o.z, o.ry};
    for (int k = 0; k < 8; ++k) EXPECT_NEAR(mine[k], r[k + 1], 1e-4 * std::max(1.0, std::abs(static_cast<double>(r[k + 1]))));
    const float* r2 = ref2d.data() + b * 5;
    EXPECT_NEAR(o.alpha, r2[0], 1e-4);
    // The 2D box is the projection of the 3D box, so it carries the 3D box's bound: 1e-4 relative (a 1e-4 relative
    // change of x or z moves the 2D box by up to 0.085 px at u = 850; 0.01 px was tighter than that).
    for (int k = 0; k < 4; ++k)
      EXPECT_NEAR(o.box2d[static_cast<size_t>(k)], r2[k + 1], 1e-4 * std::max(1.0, std::abs(static_cast<double>(r2[k + 1]))));
  }
  test::expect_no_validation_messages(ctx);
}

// snvc detect's preprocessing (resize, crop, normalise, pad; the network camera and f_u * b) against the
// reference's on the same frame.
void check_preprocessing(const std::string& name) {
  const std::string dir = fixture_dir();
  const std::string wpath = dir + "/" + name + ".weights.safetensors", spath = dir + "/" + name + ".stages.safetensors";
  ASSERT_TRUE(std::filesystem::exists(wpath) && std::filesystem::exists(spath)) << "missing fixture " << wpath;
  auto weights = model::SafeTensors::read(wpath);
  auto st = model::SafeTensors::read(spath);
  const auto cfg = model::MainConfig::from_json(weights.metadata().at("snvc_config"), wpath);
  const std::string root = std::string(SNVC_SOURCE_DIR) + "/tests/data/sample/training/";
  const auto calib = kitti::read_calib_file(root + "calib/000000.txt");
  const auto f = detect::prepare_frame(cfg, cv::imread(root + "image_2/000000.png"),
                                       cv::imread(root + "image_3/000000.png"), calib, "000000");
  // Both sides compute in double and round once to float: equal to a few float ulps.
  EXPECT_LE(test::rel_err(f.left, st.floats("left")), 1e-6) << name;
  EXPECT_LE(test::rel_err(f.right, st.floats("right")), 1e-6) << name;
  const auto p2 = st.floats("P2");
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) EXPECT_NEAR(f.P2(r, c), p2[static_cast<size_t>(r * 4 + c)], 1e-4 * std::max(1.0, std::abs(f.P2(r, c))));
  EXPECT_NEAR(f.fub, st.floats("fub")[0], 1e-4 * f.fub);
  EXPECT_EQ(f.crop_y0, static_cast<int>(st.floats("crop_y0")[0]));
}

}  // namespace

TEST(MainPreprocessing, Tiny) { check_preprocessing("m_tiny"); }
TEST(MainPreprocessing, FullWidth) { check_preprocessing("m_fullwidth"); }
TEST(MainParity, Tiny) { check_case("m_tiny"); }
TEST(MainParity, FullWidth) { check_case("m_fullwidth"); }
