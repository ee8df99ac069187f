// snvc detect end to end on the bundled sample (synthesised weights: the pipeline, its outputs and its error
// discipline; the boxes' quality belongs to trained weights and the evaluation, not to this test).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>

#include "common/cli_run.hpp"
#include "snvc/kitti/label.hpp"

namespace fs = std::filesystem;

namespace {

const std::string kSample = std::string(SNVC_SOURCE_DIR) + "/tests/data/sample/training";

using test::CliRun;
CliRun run(const std::string& args, const fs::path& log, const std::string& env = "") {
  return test::run_snvc("detect " + args, log, env);
}
fs::path fresh_dir(const std::string& name) { return test::fresh_dir("detect", name); }

}  // namespace

TEST(DetectCli, SampleFramesGiveLabelsDepthAndPictures) {
  const fs::path d = fresh_dir("ok");
  std::ofstream(d / "split.txt") << "000000\n000003\n";
  const CliRun r = run("--data '" + kSample + "' --out '" + (d / "out").string() + "' --random-weights 1 --split '" +
                           (d / "split.txt").string() + "' --max-boxes 7 --depth-out '" + (d / "depth").string() +
                           "' --bev-out '" + (d / "bev").string() + "'",
                       d / "log.txt");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("in 2 frames with M (tiny, random weights)"), std::string::npos) << r.output;
  for (const char* id : {"000000", "000003"}) {
    SCOPED_TRACE(id);
    const auto boxes = snvc::kitti::read_label_file((d / "out" / (std::string(id) + ".txt")).string());
    ASSERT_FALSE(boxes.empty()) << "synthesised weights put every anchor above the threshold";
    EXPECT_LE(boxes.size(), 7u);
    for (size_t i = 0; i < boxes.size(); ++i) {
      ASSERT_TRUE(boxes[i].score.has_value());
      if (i) {
        EXPECT_LE(*boxes[i].score, *boxes[i - 1].score);
      }
      EXPECT_EQ(boxes[i].type, "Car");
      EXPECT_GT(boxes[i].h, 0);
      EXPECT_GE(boxes[i].box2d[0], 0);
      EXPECT_LE(boxes[i].box2d[2], 1241);
    }
    const cv::Mat depth = cv::imread((d / "depth" / (std::string(id) + ".png")).string(), cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(depth.empty());
    EXPECT_EQ(depth.type(), CV_16U);
    EXPECT_EQ(depth.cols, 1242);
    EXPECT_EQ(depth.rows, 375);
    double lo = 0, hi = 0;
    cv::minMaxLoc(depth, &lo, &hi);
    // The soft-argmax of the tiny preset lies between its first and last depth labels (2 m .. 33.5 m).
    EXPECT_GE(lo, 2.0 * 256 - 1);
    EXPECT_LE(hi, 33.5 * 256 + 1);
    EXPECT_TRUE(fs::exists(d / "bev" / (std::string(id) + "_bev.png")));
  }
  EXPECT_FALSE(fs::exists(d / "out" / "000001.txt")) << "only the split's frames";
}

TEST(DetectCli, DefaultsToTheShippedWeights) {
  const fs::path d = fresh_dir("default");
  std::ofstream(d / "split.txt") << "000001\n";
  const CliRun r = run("--data '" + kSample + "' --out '" + (d / "out").string() + "' --split '" +
                           (d / "split.txt").string() + "'",
                       d / "log.txt");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("with M (tiny)"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(d / "out" / "000001.txt"));
}

TEST(DetectCli, UsageErrorsExitTwo) {
  const fs::path d = fresh_dir("usage");
  EXPECT_EQ(run("--out x --random-weights 1", d / "log.txt").code, 2);
  EXPECT_EQ(run("--data '" + kSample + "' --out x --weights w.safetensors --random-weights 1", d / "log.txt").code, 2);
  EXPECT_EQ(run("--data '" + kSample + "' --out x --random-weights 1 --weights w.safetensors", d / "log.txt").code, 2);
  EXPECT_EQ(run("--data '" + kSample + "' --out x --random-weights 1 --score 1.5", d / "log.txt").code, 2);
  EXPECT_EQ(run("--data '" + kSample + "' --out x --random-weights 1 --preset Q", d / "log.txt").code, 2);
  const CliRun h = run("--help", d / "log.txt");
  EXPECT_EQ(h.code, 0);
  EXPECT_NE(h.output.find("--depth-out"), std::string::npos);
  // SNVC_WEIGHTS_DIR moves the shipped files (tools/snvc/shipped_files.hpp): a folder without them is named.
  const CliRun moved = run("--data '" + kSample + "' --out '" + (d / "out").string() + "'", d / "log2.txt",
                           "SNVC_WEIGHTS_DIR='" + d.string() + "' ");
  EXPECT_EQ(moved.code, 2);
  EXPECT_NE(moved.output.find((d / "snvc-m-tiny-synthetic.safetensors").string() + " does not exist"),
            std::string::npos)
      << moved.output;
}

TEST(DetectCli, BadInputFailsCleanly) {
  const fs::path d = fresh_dir("bad");
  // A frame whose right image is missing: named in the message, nothing written.
  const fs::path data = d / "data";
  for (const char* sub : {"image_2", "image_3", "calib"}) fs::create_directories(data / sub);
  for (const char* id : {"000000", "000001"}) {
    fs::copy_file(kSample + "/image_2/" + id + ".png", data / "image_2" / (std::string(id) + ".png"));
    fs::copy_file(kSample + "/calib/" + id + ".txt", data / "calib" / (std::string(id) + ".txt"));
  }
  fs::copy_file(kSample + "/image_3/000000.png", data / "image_3" / "000000.png");
  CliRun r = run("--data '" + data.string() + "' --out '" + (d / "out").string() + "' --random-weights 1", d / "log.txt");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("image_3/000001.png"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(d / "out" / "000000.txt"));
  // --out names a file: reported by name before the weights are read (the weight file here does not exist).
  std::ofstream(d / "a_file") << "x";
  r = run("--data '" + kSample + "' --out '" + (d / "a_file").string() + "' --weights /nonexistent.safetensors",
          d / "log.txt");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find((d / "a_file").string() + ": exists and is not a folder"), std::string::npos) << r.output;
  // The V-A weight file is not M's.
  r = run("--data '" + kSample + "' --out '" + (d / "out2").string() + "' --weights '" + std::string(SNVC_SOURCE_DIR) +
              "/weights/snvc-va-tiny-synthetic.safetensors'",
          d / "log.txt");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("not the main-scale network M"), std::string::npos) << r.output;
  // A truncated weight file names itself.
  {
    std::ifstream in(std::string(SNVC_SOURCE_DIR) + "/weights/snvc-va-tiny-synthetic.safetensors", std::ios::binary);
    std::string head(4096, '\0');
    in.read(head.data(), 4096);
    std::ofstream(d / "cut.safetensors", std::ios::binary) << head;
  }
  r = run("--data '" + kSample + "' --out '" + (d / "out3").string() + "' --weights '" + (d / "cut.safetensors").string() +
              "'",
          d / "log.txt");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("cut.safetensors"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(d / "out3") && !fs::is_empty(d / "out3"));
  // A right image whose PNG data is cut off after a valid header: decoded up front, so reported before the weights
  // are read (the weight file here does not exist) and before any output.
  {
    std::ifstream in(kSample + "/image_3/000000.png", std::ios::binary);
    std::string head(200, '\0');
    in.read(head.data(), 200);
    std::ofstream(data / "image_3" / "000001.png", std::ios::binary) << head;
  }
  r = run("--data '" + data.string() + "' --out '" + (d / "out4").string() + "' --weights /nonexistent.safetensors",
          d / "log.txt");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("image_3/000001.png: cannot decode the PNG image"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(d / "out4" / "000000.txt"));
}

namespace {

std::vector<std::vector<std::string>> token_lines(const fs::path& p) {
  std::ifstream f(p);
  std::vector<std::vector<std::string>> out;
  std::string line;
  while (std::getline(f, line)) {
    std::istringstream s(line);
    std::vector<std::string> t;
    std::string w;
    while (s >> w) t.push_back(w);
    out.push_back(t);
  }
  return out;
}

}  // namespace

TEST(DetectCascade, BudgetsChooseWhichBoxesV_ARefines) {
  const fs::path d = fresh_dir("cascade");
  std::ofstream(d / "split.txt") << "000000\n";
  const std::string common = "--data '" + kSample + "' --random-weights 1 --split '" + (d / "split.txt").string() + "'";
  ASSERT_EQ(run(common + " --out '" + (d / "none").string() + "'", d / "log.txt").code, 0);
  const CliRun top = run(common + " --out '" + (d / "top").string() + "' --refine va --refine-budget top:2", d / "l2.txt");
  ASSERT_EQ(top.code, 0) << top.output;
  EXPECT_NE(top.output.find("V-A (budget top 2)"), std::string::npos) << top.output;
  EXPECT_NE(top.output.find("outside the budget"), std::string::npos) << top.output;
  const auto a = token_lines(d / "none" / "000000.txt"), b = token_lines(d / "top" / "000000.txt");
  ASSERT_EQ(a.size(), b.size());
  ASSERT_GT(a.size(), 2u);
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].size(), 16u);
    for (size_t k = 0; k < 16; ++k) {
      // Only the two best boxes may change, and only in alpha (3), x (11), z (13) and rotation_y (14).
      const bool may_change = i < 2 && (k == 3 || k == 11 || k == 13 || k == 14);
      if (!may_change) {
        EXPECT_EQ(a[i][k], b[i][k]) << "line " << i << " field " << k;
      }
    }
  }
  // The counts add up, and a refined box moved.
  size_t R = 0, F = 0, P = 0, S = 0;
  const size_t at = top.output.find("refined ", top.output.find("V-A (budget"));
  ASSERT_NE(at, std::string::npos);
  ASSERT_EQ(std::sscanf(top.output.c_str() + at, "refined %zu (%zu kept by the filter, %zu outside a view, %zu outside",
                        &R, &F, &P, &S),
            4)
      << top.output;
  EXPECT_EQ(R + F + P, 2u);
  EXPECT_EQ(S, a.size() - 2);
  if (R > 0) {
    EXPECT_TRUE(a[0] != b[0] || a[1] != b[1]);
  }
  // Nothing is beyond 1 km: nothing refined, the output equals M's.
  const CliRun far = run(common + " --out '" + (d / "far").string() + "' --refine va --refine-budget beyond:1000",
                         d / "l3.txt");
  ASSERT_EQ(far.code, 0) << far.output;
  EXPECT_NE(far.output.find("refined 0 (0 kept by the filter, 0 outside a view, " + std::to_string(a.size()) +
                            " outside the budget)"),
            std::string::npos)
      << far.output;
  EXPECT_EQ(token_lines(d / "far" / "000000.txt"), a);
  EXPECT_EQ(run(common + " --out x --refine vx", d / "l4.txt").code, 2);
  EXPECT_EQ(run(common + " --out x --refine va --refine-budget top:0", d / "l4.txt").code, 2);
  EXPECT_EQ(run(common + " --out x --refine va --refine-budget soon", d / "l4.txt").code, 2);
}

// A cascade policy (detect/cascade_policy.hpp) on the sample frame: blend 0 gives M's boxes, blend 0.5 the midpoint
// of M's and V's, and rescoring lowers the refined boxes' scores (file re-sorted); misuse is a usage error, a bad
// policy file an error naming it before any network is built.
TEST(DetectCascade, PolicyBlendsAndRescores) {
  const fs::path d = fresh_dir("policy");
  std::ofstream(d / "split.txt") << "000000\n";
  const std::string common = "--data '" + kSample + "' --random-weights 1 --split '" + (d / "split.txt").string() + "'";
  auto policy = [&](const std::string& name, double blend, double tau) {
    const fs::path p = d / (name + ".json");
    std::ofstream(p) << R"({"format": "snvc-cascade-policy", "version": 1, "budget": "top:2", "score_below": 0,
                            "depth_beyond": 1e9, "blend_certain": )" << blend << R"(, "blend_uncertain": 0,
                            "rescore_tau": )" << tau << "}";
    return p.string();
  };
  ASSERT_EQ(run(common + " --out '" + (d / "none").string() + "'", d / "l0.txt").code, 0);
  const CliRun top = run(common + " --out '" + (d / "top").string() + "' --refine va --refine-budget top:2", d / "l1.txt");
  ASSERT_EQ(top.code, 0) << top.output;
  const CliRun keep = run(common + " --out '" + (d / "keep").string() + "' --refine va --refine-policy '" +
                              policy("keep", 0, 0) + "'", d / "l2.txt");
  ASSERT_EQ(keep.code, 0) << keep.output;
  EXPECT_NE(keep.output.find("V-A (policy: budget top 2"), std::string::npos) << keep.output;
  // blend 0 without rescoring: V's result could not change a box, so V does not run for them
  EXPECT_NE(keep.output.find("refined 0 (0 kept by the filter, 0 outside a view, " +
                             std::to_string(token_lines(d / "none" / "000000.txt").size() - 2) +
                             " outside the budget, 2 kept as M's by the policy)"),
            std::string::npos)
      << keep.output;
  const auto m = token_lines(d / "none" / "000000.txt"), v = token_lines(d / "top" / "000000.txt");
  EXPECT_EQ(token_lines(d / "keep" / "000000.txt"), m);
  const CliRun half = run(common + " --out '" + (d / "half").string() + "' --refine va --refine-policy '" +
                              policy("half", 0.5, 0.5) + "'", d / "l3.txt");
  ASSERT_EQ(half.code, 0) << half.output;
  const auto h = snvc::kitti::read_label_file((d / "half" / "000000.txt").string());
  const auto mo = snvc::kitti::read_label_file((d / "none" / "000000.txt").string());
  const auto vo = snvc::kitti::read_label_file((d / "top" / "000000.txt").string());
  ASSERT_EQ(h.size(), mo.size());
  ASSERT_GT(mo.size(), 2u);
  for (size_t i = 1; i < h.size(); ++i) EXPECT_GE(*h[i - 1].score, *h[i].score) << "line " << i;  // re-sorted
  for (size_t b = 0; b < 2; ++b) {  // each of M's two best boxes: found in the output by its 2D box
    size_t k = 0;
    while (k < h.size() && h[k].box2d != mo[b].box2d) ++k;
    ASSERT_LT(k, h.size());
    EXPECT_NEAR(h[k].x, 0.5 * (mo[b].x + vo[b].x), 0.011);  // files hold 2 decimals
    EXPECT_NEAR(h[k].z, 0.5 * (mo[b].z + vo[b].z), 0.011);
    // score * exp(-(d / 0.5)^2); d from 2-decimal files is off by up to 0.0142 m, which moves the factor by up
    // to 2 d 0.0142 / 0.5^2 of itself (plus the 4-decimal rounding of the scores)
    const double dist = std::hypot(vo[b].x - mo[b].x, vo[b].z - mo[b].z);
    const double want = *mo[b].score * std::exp(-dist * dist / 0.25);
    EXPECT_NEAR(*h[k].score, want, 2e-4 + want * 2 * (dist + 0.0142) * 0.0142 / 0.25);
    EXPECT_LE(*h[k].score, *mo[b].score);
  }
  EXPECT_EQ(run(common + " --out x --refine va --refine-budget top:2 --refine-policy '" + policy("p", 1, 0) + "'",
                d / "l4.txt").code, 2);
  EXPECT_EQ(run(common + " --out x --refine-policy '" + policy("p", 1, 0) + "'", d / "l4.txt").code, 2);
  std::ofstream(d / "bad.json") << R"({"format": "snvc-cascade-policy", "version": 1})";
  const CliRun bad = run(common + " --out '" + (d / "bad").string() + "' --refine va --refine-policy '" +
                             (d / "bad.json").string() + "'", d / "l5.txt");
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.output.find((d / "bad.json").string() + ": cascade policy lacks \"budget\""), std::string::npos)
      << bad.output;
  EXPECT_FALSE(fs::exists(d / "bad" / "000000.txt"));
}

// V-S in the cascade (random V-S weights of the vs_tiny parity fixture on M's random-weight volume): the budget's
// boxes, and only their x, z, rotation_y and alpha, may change; the summary counts add up; V-A weights are refused.
TEST(DetectCascade, V_SRefinesFromM_sVolume) {
  const char* fx = std::getenv("SNVC_FIXTURE_DIR");
  ASSERT_NE(fx, nullptr) << "SNVC_FIXTURE_DIR (the parity fixtures) is not set";
  const std::string vs = std::string(fx) + "/vs_tiny.weights.safetensors";
  ASSERT_TRUE(fs::exists(vs)) << vs;
  const fs::path d = fresh_dir("cascade_vs");
  std::ofstream(d / "split.txt") << "000000\n";
  const std::string common = "--data '" + kSample + "' --random-weights 1 --split '" + (d / "split.txt").string() + "'";
  ASSERT_EQ(run(common + " --out '" + (d / "none").string() + "'", d / "log.txt").code, 0);
  const CliRun top = run(common + " --out '" + (d / "top").string() + "' --refine vs --refine-weights '" + vs +
                             "' --refine-budget top:3 --refine-batch 2",
                         d / "l2.txt");
  ASSERT_EQ(top.code, 0) << top.output;
  const auto a = token_lines(d / "none" / "000000.txt"), b = token_lines(d / "top" / "000000.txt");
  ASSERT_EQ(a.size(), b.size());
  ASSERT_GT(a.size(), 3u);
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].size(), 16u);
    for (size_t k = 0; k < 16; ++k) {
      const bool may_change = i < 3 && (k == 3 || k == 11 || k == 13 || k == 14);
      if (!may_change) {
        EXPECT_EQ(a[i][k], b[i][k]) << "line " << i << " field " << k;
      }
    }
  }
  size_t R = 0, F = 0, P = 0, S = 0;
  const size_t at = top.output.find("refined ", top.output.find("V-S (budget top 3)"));
  ASSERT_NE(at, std::string::npos) << top.output;
  ASSERT_EQ(std::sscanf(top.output.c_str() + at,
                        "refined %zu (%zu kept by the filter, %zu outside M's volume, %zu outside", &R, &F, &P, &S),
            4)
      << top.output;
  EXPECT_EQ(R + F + P, 3u);
  EXPECT_EQ(S, a.size() - 3);
  if (R > 0) {
    EXPECT_TRUE(a[0] != b[0] || a[1] != b[1] || a[2] != b[2]);
  }
  // V-A weights for --refine vs (and V-S weights for --refine va) are refused, naming the file.
  const std::string va = std::string(fx) + "/tiny_bn.weights.safetensors";
  const CliRun wrong = run(common + " --out '" + (d / "w").string() + "' --refine vs --refine-weights '" + va + "'",
                           d / "l3.txt");
  EXPECT_NE(wrong.code, 0);
  EXPECT_NE(wrong.output.find("holds V-A, not V-S"), std::string::npos) << wrong.output;
  const CliRun wrong2 = run(common + " --out '" + (d / "w2").string() + "' --refine va --refine-weights '" + vs + "'",
                            d / "l4.txt");
  EXPECT_NE(wrong2.code, 0);
  EXPECT_NE(wrong2.output.find("holds V-S, not V-A"), std::string::npos) << wrong2.output;
  EXPECT_FALSE(fs::exists(d / "w" / "000000.txt"));
}

// Stereo alignment as the cascade's V (refine/stereo_align.hpp) on the sample frame: only the budget's boxes, and
// only their alpha, x and z, change; a moved box moved along its viewing ray; the counts add up; weights are
// refused. With the shipped M and no budget, the shipped alignment policy is the default.
TEST(DetectCascade, StereoAlignmentMovesTheBudgetsBoxesAlongTheirRays) {
  const fs::path d = fresh_dir("cascade_align");
  std::ofstream(d / "split.txt") << "000000\n";
  const std::string common = "--data '" + kSample + "' --random-weights 1 --split '" + (d / "split.txt").string() + "'";
  ASSERT_EQ(run(common + " --out '" + (d / "none").string() + "'", d / "log.txt").code, 0);
  const CliRun top = run(common + " --out '" + (d / "top").string() + "' --refine align --refine-budget top:3",
                         d / "l2.txt");
  ASSERT_EQ(top.code, 0) << top.output;
  const auto a = token_lines(d / "none" / "000000.txt"), b = token_lines(d / "top" / "000000.txt");
  ASSERT_EQ(a.size(), b.size());
  ASSERT_GT(a.size(), 3u);
  size_t moved = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].size(), 16u);
    for (size_t k = 0; k < 16; ++k) {
      const bool may_change = i < 3 && (k == 3 || k == 11 || k == 13);
      if (!may_change) {
        EXPECT_EQ(a[i][k], b[i][k]) << "line " << i << " field " << k;
      }
    }
    const double dx = std::stod(b[i][11]) - std::stod(a[i][11]), dz = std::stod(b[i][13]) - std::stod(a[i][13]);
    const double move = std::hypot(dx, dz);
    if (move > 0.2) {
      // The ray from the left camera's centre (x = -P2[0,3] / fx = -0.062 m in the sample's calibration) through
      // the box; the files' 2 decimals leave the direction uncertain by ~0.014 / move.
      const double rx = std::stod(a[i][11]) + 0.062, rz = std::stod(a[i][13]);
      EXPECT_LT(std::abs(dx * rz - dz * rx) / (move * std::hypot(rx, rz)), 0.02 / move + 1e-3) << "line " << i;
      ++moved;
    }
  }
  size_t R = 0, F = 0, P = 0, H = 0, S = 0;
  const size_t at = top.output.find("refined ", top.output.find("stereo alignment (budget"));
  ASSERT_NE(at, std::string::npos) << top.output;
  ASSERT_EQ(std::sscanf(top.output.c_str() + at,
                        "refined %zu (%zu kept by the filter, %zu with too few visible points, %zu of them hidden by "
                        "other detections, %zu outside",
                        &R, &F, &P, &H, &S),
            5)
      << top.output;
  EXPECT_EQ(R + F + P, 3u);
  EXPECT_LE(H, P);
  EXPECT_EQ(S, a.size() - 3);
  EXPECT_GT(R, 0u);
  EXPECT_EQ(run(common + " --out x --refine align --refine-weights w.safetensors", d / "l3.txt").code, 2);

  const std::string shipped = "--data '" + kSample + "' --split '" + (d / "split.txt").string() + "'";
  const CliRun def = run(shipped + " --out '" + (d / "def").string() + "' --refine align", d / "l4.txt");
  ASSERT_EQ(def.code, 0) << def.output;
  EXPECT_NE(def.output.find("stereo alignment (policy: budget"), std::string::npos) << def.output;

  // The shipped policy halves the score of the boxes other detections hide: the same policy without
  // "hidden_score" gives the same boxes, and exactly the ones the summary counts as hidden differ, in the score.
  const std::string policy_path = std::string(SNVC_SOURCE_DIR) + "/weights/cascade-policy-align-tiny.json";
  std::ifstream in(policy_path);
  std::string policy((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string key = "\"hidden_score\": 0.5,";
  ASSERT_NE(policy.find(key), std::string::npos) << policy_path;
  policy.erase(policy.find(key), key.size());
  std::ofstream(d / "keep.json") << policy;
  const CliRun keep = run(shipped + " --out '" + (d / "keep").string() + "' --refine align --refine-policy '" +
                              (d / "keep.json").string() + "'",
                          d / "l5.txt");
  ASSERT_EQ(keep.code, 0) << keep.output;
  size_t hidden = 0;
  const size_t h_at = def.output.find("with too few visible points, ");
  ASSERT_NE(h_at, std::string::npos) << def.output;
  ASSERT_EQ(std::sscanf(def.output.c_str() + h_at, "with too few visible points, %zu of them hidden", &hidden), 1);
  EXPECT_GT(hidden, 0u);  // the sample frame has false detections behind nearer cars
  auto kd = token_lines(d / "keep" / "000000.txt"), dd = token_lines(d / "def" / "000000.txt");
  ASSERT_EQ(kd.size(), dd.size());
  size_t lowered = 0;
  for (const auto& k : kd) {
    const auto same_box = [&](const std::vector<std::string>& t) { return std::equal(t.begin(), t.end() - 1, k.begin()); };
    const auto it = std::find_if(dd.begin(), dd.end(), same_box);
    ASSERT_NE(it, dd.end()) << "a box of the policy without hidden_score is missing";
    if ((*it)[15] != k[15]) {
      EXPECT_NEAR(std::stod((*it)[15]), 0.5 * std::stod(k[15]), 1e-4);
      ++lowered;
    }
    dd.erase(it);
  }
  EXPECT_EQ(lowered, hidden);
}
