// Slow (label "slow"): one proposal at the full paper config (crop 512, grid 32x128x192, HRNet-W32, dim 32)
// end to end against the PyTorch reference (fixture case paper_bn of tools/make_parity_fixtures.py), with the
// run time and the activation arena printed.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "common/vk_test.hpp"
#include "snvc/model/config.hpp"
#include "snvc/model/safetensors.hpp"
#include "snvc/model/vernier_net.hpp"

using namespace snvc;

TEST(SlowParity, PaperConfigOneProposal) {
  const char* dir = std::getenv("SNVC_FIXTURE_DIR");
  ASSERT_NE(dir, nullptr) << "SNVC_FIXTURE_DIR is set by ctest (fixture step slow.paper_fixture)";
  const std::string w = std::string(dir) + "/paper_bn.weights.safetensors", s = std::string(dir) + "/paper_bn.stages.safetensors";
  ASSERT_TRUE(std::filesystem::exists(w) && std::filesystem::exists(s)) << w;
  auto weights = model::SafeTensors::read(w);
  auto cfg = model::Config::from_json(weights.metadata().at("snvc_config"), w);
  EXPECT_EQ(cfg.grid, (std::array<int, 3>{32, 128, 192}));
  EXPECT_EQ(cfg.crop, 512);
  model::NetOptions opt;
  opt.keep_stages = true;
  auto& ctx = test::context();
  const auto t0 = std::chrono::steady_clock::now();
  model::VernierNet net(ctx, cfg, weights, 1, opt);
  const auto t1 = std::chrono::steady_clock::now();
  {
    auto stages = model::SafeTensors::read(s);
    net.run(stages.floats("left_crop"), stages.floats("right_crop"), stages.floats("left_grid"),
            stages.floats("right_grid"));
    const auto t2 = std::chrono::steady_clock::now();
    std::printf("[ paper ] build %.1f s, first run (incl. JIT) %.1f s, %.1f GMAC\n",
                std::chrono::duration<double>(t1 - t0).count(), std::chrono::duration<double>(t2 - t1).count(),
                net.macs() * 1e-9);
    for (const char* st : {"feat_left", "feat_right", "voxel", "trunk", "occupancy", "ncf"}) {
      const double err = test::rel_err(net.read(st), stages.floats(st));
      std::printf("[ paper ] %-10s rel err %.2e\n", st, err);
      EXPECT_LE(err, 1e-4) << st;
    }
    const auto c = net.read("coordinates"), want = stages.floats("coordinates");
    double m = 0;
    for (size_t i = 0; i < c.size(); ++i) m = std::max(m, std::fabs(static_cast<double>(c[i]) - want[i]));
    EXPECT_LE(m, 1e-5);
  }
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  std::printf("[ paper ] activation arena %.1f MiB (%.1f MiB without reuse; stages kept for comparison), "
              "process peak RSS %.0f MiB\n",
              net.arena_bytes() / 1048576.0, net.unshared_activation_bytes() / 1048576.0, ru.ru_maxrss / 1024.0);
  test::expect_no_validation_messages(ctx);
}
