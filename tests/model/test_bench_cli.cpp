// snvc bench model: the command a user runs to measure per-proposal latency (figures are not checked against
// targets here: timings belong to the benchmark, not to unit tests; only that they are produced and consistent).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "common/cli_run.hpp"

namespace fs = std::filesystem;

namespace {


using test::CliRun;
CliRun run(const std::string& args, const fs::path& log) { return test::run_snvc(args, log); }

}  // namespace

TEST(BenchCli, TinyPresetWritesConsistentJson) {
  const fs::path dir = fs::temp_directory_path() / ("snvc_bench_cli_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const CliRun r = run("bench model --preset tiny --batch 1,2 --reps 1 --per-layer --json '" +
                           (dir / "b.json").string() + "'",
                       dir / "log.txt");
  ASSERT_EQ(r.code, 0) << r.output;
  std::ifstream f(dir / "b.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  EXPECT_EQ(j["weights"], "synthesised");
  EXPECT_EQ(j["config"]["preset"], "tiny");
  ASSERT_EQ(j["batches"].size(), 2u);
  const auto& b1 = j["batches"][0];
  const auto& b2 = j["batches"][1];
  EXPECT_EQ(b1["batch"], 1);
  EXPECT_EQ(b2["batch"], 2);
  for (const auto* b : {&b1, &b2}) {
    EXPECT_GT((*b)["ms_per_proposal"].get<double>(), 0.0);
    EXPECT_GT((*b)["gflops"].get<double>(), 0.0);
    EXPECT_FALSE((*b)["layers"].empty());
    double layer_ms = 0;
    for (const auto& l : (*b)["layers"]) layer_ms += l["ms"].get<double>();
    EXPECT_GT(layer_ms, 0.0);
  }
  // Inputs from the bundled sample's real boxes; every convolution's cost is on a timed row of its label.
  EXPECT_GE(j["inputs"]["boxes"].get<int>(), 1);
  double conv_gflop = 0;
  for (const auto& l : b2["layers"])
    if (l.contains("gflop")) {
      conv_gflop += l["gflop"].get<double>();
      EXPECT_NE(l["shape"].get<std::string>().find("conv"), std::string::npos) << l;
    }
  EXPECT_NEAR(conv_gflop, b2["gflop"].get<double>(), 1e-6 * b2["gflop"].get<double>());
  EXPECT_NE(r.output.find("GFLOP/s"), std::string::npos);
  // Device memory held: the activations pool holds at least the arena, and weights are there.
  EXPECT_GE(b2["device_memory"]["activations_mib"].get<double>(), b2["arena_mib"].get<double>() - 1e-9);
  EXPECT_GT(b2["device_memory"]["weights_mib"].get<double>(), 1.0);
  // The work per proposal is the same at every batch size; the activation arena grows with the batch.
  EXPECT_NEAR(b2["gflop"].get<double>(), 2 * b1["gflop"].get<double>(), 1e-6 * b2["gflop"].get<double>());
  EXPECT_GT(b2["arena_mib"].get<double>(), 1.5 * b1["arena_mib"].get<double>());
  fs::remove_all(dir);
}

TEST(BenchCli, BadArgumentsAreUsageErrors) {
  const fs::path dir = fs::temp_directory_path() / ("snvc_bench_bad_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  EXPECT_EQ(run("bench model --preset nope", dir / "l.txt").code, 2);
  EXPECT_EQ(run("bench model --preset tiny --batch 0", dir / "l.txt").code, 2);
  EXPECT_EQ(run("bench model", dir / "l.txt").code, 2);
  EXPECT_EQ(run("bench model --model main --preset tiny --inputs /tmp", dir / "l.txt").code, 2);
  const CliRun no_labels = run("bench model --preset tiny --inputs '" + dir.string() + "'", dir / "l.txt");
  EXPECT_EQ(no_labels.code, 1);
  EXPECT_NE(no_labels.output.find("label_2"), std::string::npos) << no_labels.output;
  const CliRun r = run("bench model --weights '" + (dir / "missing.safetensors").string() + "'", dir / "l.txt");
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("missing.safetensors"), std::string::npos) << r.output;
  EXPECT_EQ(run("bench --help", dir / "l.txt").code, 0);
  fs::remove_all(dir);
}

TEST(BenchCli, MainModelTinyWritesConsistentJson) {
  const fs::path dir = fs::temp_directory_path() / ("snvc_bench_main_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const CliRun r = run("bench model --model main --preset tiny --reps 1 --per-layer --json '" +
                           (dir / "m.json").string() + "'",
                       dir / "log.txt");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("peak of live activations"), std::string::npos) << r.output;
  std::ifstream f(dir / "m.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  EXPECT_EQ(j["model"], "snvc-m");
  EXPECT_EQ(j["config"]["preset"], "tiny");
  EXPECT_GT(j["ms_per_frame"].get<double>(), 0.0);
  // R-tiny: 16.0 GMAC per frame by the spec's PyTorch forward-hook count (docs/spec/main_scale.md §12.2, rounded to
  // 0.1), less what the engine skips: the right image's F_sem (3x3 224->32 and 32->16 on 32x104: 0.23 GMAC) and
  // the centerness head (0.01 GMAC).
  EXPECT_NEAR(j["gflop"].get<double>(), 2 * (16.0 - 0.24), 2 * 0.06);
  EXPECT_LE(j["live_peak_mib"].get<double>(), j["arena_mib"].get<double>() + 1e-9);
  EXPECT_FALSE(j["layers"].empty());
  EXPECT_EQ(run("bench model --model main --preset tiny --batch 2", dir / "l.txt").code, 2);
  EXPECT_EQ(run("bench model --model other --preset tiny", dir / "l.txt").code, 2);
  fs::remove_all(dir);
}

// --save-inputs then --load-inputs (the GPU kit's path: no image decoding): the saved proposals come back, and
// files that do not fit the model or are cut short are errors naming the file.
TEST(BenchCli, LoadsTheInputsItSaved) {
  const fs::path dir = test::fresh_dir("snvc_bench_load", "inputs");
  const fs::path in = dir / "in";
  CliRun r = run("bench model --preset tiny --batch 2 --reps 1 --save-inputs '" + in.string() + "'", dir / "save.txt");
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* f : {"left_crops.npy", "right_crops.npy", "left_grid.npy", "right_grid.npy"})
    EXPECT_TRUE(fs::exists(in / f)) << f;
  r = run("bench model --preset tiny --batch 3 --reps 1 --load-inputs '" + in.string() + "' --json '" +
              (dir / "b.json").string() + "'",
          dir / "load.txt");
  ASSERT_EQ(r.code, 0) << r.output;
  std::ifstream f(dir / "b.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  EXPECT_EQ(j["inputs"]["loaded"], in.string());
  EXPECT_EQ(j["inputs"]["boxes"], 2);  // two saved, repeated to the batch of 3
  EXPECT_EQ(j["batches"][0]["batch"], 3);

  r = run("bench model --preset paper --reps 1 --load-inputs '" + in.string() + "'", dir / "paper.txt");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("left_crops.npy must be [N, 3, 512, 512]"), std::string::npos) << r.output;
  fs::resize_file(in / "right_grid.npy", fs::file_size(in / "right_grid.npy") - 8);
  r = run("bench model --preset tiny --reps 1 --load-inputs '" + in.string() + "'", dir / "cut.txt");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("right_grid.npy holds"), std::string::npos) << r.output;
  r = run("bench model --preset tiny --inputs '" + in.string() + "' --load-inputs '" + in.string() + "'",
          dir / "both.txt");
  EXPECT_EQ(r.code, 2) << r.output;
}
