// The engine's V-A and V-S networks against the PyTorch reference (tools/snvc_ref), stage by stage, on fixtures written by
// tools/make_parity_fixtures.py (random weights with calibrated BatchNorm statistics, fixed seeds).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "common/vk_test.hpp"
#include "snvc/error.hpp"
#include "snvc/geometry/roi.hpp"
#include "snvc/model/config.hpp"
#include "snvc/model/main_config.hpp"
#include "snvc/model/safetensors.hpp"
#include "snvc/model/vernier_net.hpp"

using namespace snvc;

namespace {

std::string fixture_dir() {
  if (const char* d = std::getenv("SNVC_FIXTURE_DIR")) return d;
  return std::string(SNVC_SOURCE_DIR) + "/tests/model/fixtures";
}

double max_abs_diff(const std::vector<float>& a, const std::vector<float>& b) {
  double m = 0;
  for (size_t i = 0; i < a.size(); ++i) m = std::max(m, std::fabs(static_cast<double>(a[i]) - b[i]));
  return a.size() == b.size() ? m : INFINITY;
}

struct Fixture {
  model::SafeTensors weights, stages;
  model::Config cfg;
};

// <case>.weights/.stages.safetensors of the fixture folder; snvc::Error (a test failure) when missing.
Fixture load_fixture(const std::string& name) {
  const std::string dir = fixture_dir();
  const std::string wpath = dir + "/" + name + ".weights.safetensors", spath = dir + "/" + name + ".stages.safetensors";
  if (!std::filesystem::exists(wpath) || !std::filesystem::exists(spath))
    throw Error("missing fixture " + wpath + " (generate with: /usr/bin/python3 tools/make_parity_fixtures.py)");
  auto weights = model::SafeTensors::read(wpath);
  auto cfg = model::Config::from_json(weights.metadata().at("snvc_config"), wpath);
  return {std::move(weights), model::SafeTensors::read(spath), cfg};
}

void check_case(const std::string& name) {
  const auto [weights, stages, cfg] = load_fixture(name);
  const int batch = static_cast<int>(stages.info("left_crop").shape[0]);
  auto& ctx = test::context();
  model::NetOptions opt;
  opt.keep_stages = true;
  model::VernierNet net(ctx, cfg, weights, batch, opt);
  const auto lc = stages.floats("left_crop"), rc = stages.floats("right_crop");
  const auto lg = stages.floats("left_grid"), rg = stages.floats("right_grid");
  net.run(lc, rc, lg, rg);
  // A second run replays the recorded command buffer (its time is printed for information, not asserted).
  const auto t0 = std::chrono::steady_clock::now();
  net.run(lc, rc, lg, rg);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::printf("[ %s ] batch %d: %.1f ms per run (replay), %.2f GMAC\n", name.c_str(), batch, ms, net.macs() * 1e-9);
  for (const char* s : {"feat_left", "feat_right", "voxel", "trunk", "occupancy", "ncf"}) {
    SCOPED_TRACE(name + " stage " + s);
    ASSERT_EQ(net.stage_shape(s), stages.info(s).shape);
    // fp32 through ~100 layers in another summation order than PyTorch's: 1e-4 relative (issue 3's bound).
    const double err = test::rel_err(net.read(s), stages.floats(s));
    std::printf("[ %s ] %-12s rel err %.2e\n", name.c_str(), s, err);
    EXPECT_LE(err, 1e-4);
  }
  const auto coords = net.read("coordinates");
  EXPECT_LE(max_abs_diff(coords, stages.floats("coordinates")), 1e-5) << name;
  {
    // Without keep_stages the engine samples the voxel straight into conv1's packed input (no NCDHW voxel):
    // the same outputs.
    model::VernierNet fused(ctx, cfg, weights, batch);
    fused.run(lc, rc, lg, rg);
    const double err = test::rel_err(fused.read("ncf"), stages.floats("ncf"));
    std::printf("[ %s ] fused voxel: ncf rel err %.2e, activations %.1f MiB\n", name.c_str(), err,
                fused.arena_bytes() / 1048576.0);
    EXPECT_LE(err, 1e-4);
    EXPECT_LE(max_abs_diff(fused.read("coordinates"), stages.floats("coordinates")), 1e-5) << name;
  }
  test::expect_no_validation_messages(ctx);
  std::printf("[ %s ] activations %.1f MiB (%.1f MiB without reuse), %zu dispatches\n", name.c_str(),
              net.arena_bytes() / 1048576.0, net.unshared_activation_bytes() / 1048576.0, net.dispatches());
}

// V-S: the engine computes the GV grid of the fixture's boxes itself (geometry::gv_grid against the reference's
// proposal_gv_grid), samples the fixture's GV on the device and runs the trunk and heads.
void check_vs_case(const std::string& name) {
  const auto [weights, stages, cfg] = load_fixture(name);
  ASSERT_TRUE(cfg.sampled());
  const auto boxes = stages.floats("boxes");
  const int batch = static_cast<int>(stages.info("boxes").shape[0]);
  const auto m = model::MainConfig::preset_named("tiny");
  const geometry::VolumeRange range{m.grid_x, m.grid_y, m.grid_z};
  const size_t pn = 3 * static_cast<size_t>(cfg.grid[0]) * cfg.grid[1] * cfg.grid[2];
  std::vector<float> grid(batch * pn);
  for (int n = 0; n < batch; ++n) {
    const float* b = boxes.data() + 7 * n;
    geometry::gv_grid({b[0], b[1], b[2], b[3], b[4], b[5], b[6]}, cfg, range, grid.data() + n * pn);
  }
  EXPECT_LE(max_abs_diff(grid, stages.floats("gv_grid")), 1e-6);

  auto& ctx = test::context();
  const auto& gs = stages.info("gv").shape;
  vk::Tensor gv = vk::Tensor::create(ctx, gs, "gv");
  gv.upload(ctx, stages.floats("gv"));
  model::NetOptions opt;
  opt.keep_stages = true;
  opt.gv = &gv;
  model::VernierNet net(ctx, cfg, weights, batch, opt);
  net.run_sampled(grid);
  for (const char* s : {"voxel", "trunk", "ncf"}) {
    SCOPED_TRACE(name + " stage " + s);
    ASSERT_EQ(net.stage_shape(s), stages.info(s).shape);
    const double err = test::rel_err(net.read(s), stages.floats(s));
    std::printf("[ %s ] %-12s rel err %.2e\n", name.c_str(), s, err);
    EXPECT_LE(err, 1e-4);  // as V-A's bound
  }
  EXPECT_LE(max_abs_diff(net.read("coordinates"), stages.floats("coordinates")), 1e-5) << name;
  // The second proposal's grid reaches past M's x range: those voxels are exactly zero.
  const auto voxel = net.read("voxel");
  const size_t per = voxel.size() / batch;
  const size_t zeros = std::count(voxel.begin() + per, voxel.end(), 0.0f);
  EXPECT_GT(zeros, per / 20) << "the out-of-range proposal should sample zeros";
  // V-S weights are not V-A's: no crops, and none without a volume.
  const std::vector<float> none;
  EXPECT_THROW(net.run(none, none, none, none), Error);
  EXPECT_THROW(model::VernierNet(ctx, cfg, weights, batch), Error);
  test::expect_no_validation_messages(ctx);
}

}  // namespace

TEST(Parity, VSTiny) { check_vs_case("vs_tiny"); }
TEST(Parity, TinyBatchNorm) { check_case("tiny_bn"); }
TEST(Parity, TinyGroupNorm) { check_case("tiny_gn"); }
TEST(Parity, PaperWidthBatchNorm) { check_case("paperwidth_bn"); }
