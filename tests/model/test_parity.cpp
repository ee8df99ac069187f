// The engine's V-A network against the PyTorch reference (tools/snvc_ref), stage by stage, on fixtures written by
// tools/make_parity_fixtures.py (random weights with calibrated BatchNorm statistics, fixed seeds).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "common/vk_test.hpp"
#include "snvc/model/config.hpp"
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

void check_case(const std::string& name) {
  const std::string dir = fixture_dir();
  const std::string wpath = dir + "/" + name + ".weights.safetensors", spath = dir + "/" + name + ".stages.safetensors";
  ASSERT_TRUE(std::filesystem::exists(wpath) && std::filesystem::exists(spath))
      << "missing fixture " << wpath << " (generate with: /usr/bin/python3 tools/make_parity_fixtures.py)";
  auto weights = model::SafeTensors::read(wpath);
  auto stages = model::SafeTensors::read(spath);
  auto cfg = model::Config::from_json(weights.metadata().at("snvc_config"), wpath);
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

}  // namespace

TEST(Parity, TinyBatchNorm) { check_case("tiny_bn"); }
TEST(Parity, TinyGroupNorm) { check_case("tiny_gn"); }
TEST(Parity, PaperWidthBatchNorm) { check_case("paperwidth_bn"); }
