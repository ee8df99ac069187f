// Regression against the KITTI devkit itself: fixtures/synthetic80_{gt,det}.txt (80 generated frames, the
// label files concatenated behind "== <id>" lines) and the curves the devkit's own evaluation code computed
// on them (fixtures/synthetic80_devkit_curves.txt; how they were made is written at its top). snvc eval must
// reproduce every curve bitwise, and evaluate exactly the classes and metrics the devkit evaluated.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "snvc/eval/kitti_eval.hpp"

namespace fs = std::filesystem;
using namespace snvc::eval;

namespace {

const std::string kFixtures = std::string(SNVC_SOURCE_DIR) + "/tests/eval/fixtures/";

// Splits a concatenated fixture into <dir>/<id>.txt files.
void unpack(const std::string& bundle, const fs::path& dir) {
  fs::create_directories(dir);
  std::ifstream in(bundle);
  ASSERT_TRUE(in) << bundle;
  std::ofstream out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("== ", 0) == 0) {
      out.close();
      out.open(dir / (line.substr(3) + ".txt"), std::ios::binary);
    } else {
      out << line << "\n";
    }
  }
}

}  // namespace

TEST(DevkitFixture, CurvesAreBitwiseTheDevkits) {
  const fs::path root = fs::temp_directory_path() / ("snvc_devkit_fixture_" + std::to_string(::getpid()));
  fs::remove_all(root);
  unpack(kFixtures + "synthetic80_gt.txt", root / "gt");
  unpack(kFixtures + "synthetic80_det.txt", root / "det");
  const auto frames = load_frames((root / "gt").string(), (root / "det").string());
  fs::remove_all(root);
  ASSERT_EQ(frames.size(), 80u);

  std::map<std::string, std::vector<double>> expected;  // "car 2d 0" -> 41 values
  std::ifstream in(kFixtures + "synthetic80_devkit_curves.txt");
  ASSERT_TRUE(in);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    std::string cls, metric, diff;
    ss >> cls >> metric >> diff;
    std::vector<double> v;
    std::string tok;
    while (ss >> tok) v.push_back(std::strtod(tok.c_str(), nullptr));  // %.17g round-trips exactly
    ASSERT_EQ(v.size(), 41u) << line.substr(0, 40);
    expected[cls + " " + metric + " " + diff] = v;
  }
  ASSERT_EQ(expected.size(), 36u);  // 3 classes x (2D, AOS, BEV, 3D) x 3 difficulties

  const auto r = evaluate(frames, {"Car", "Pedestrian", "Cyclist"});
  size_t compared = 0;
  for (const auto& c : r.classes) {
    std::string name = c.spec.name;
    name[0] = static_cast<char>(std::tolower(name[0]));
    for (int m = 0; m < kNumMetrics; ++m)
      for (int aos = 0; aos < (m == 0 ? 2 : 1); ++aos) {
        const std::string metric = aos ? "aos" : metric_name(static_cast<Metric>(m));
        const bool evaluated = aos ? c.aos_evaluated : c.evaluated[m];
        for (int d = 0; d < kNumDifficulties; ++d) {
          const std::string key = name + " " + metric + " " + std::to_string(d);
          ASSERT_EQ(evaluated, expected.count(key) == 1) << key;
          if (!evaluated) continue;
          const Curve& got = aos ? c.curves[m][d].aos : c.curves[m][d].precision;
          for (int t = 0; t < kSamplePoints; ++t)
            EXPECT_EQ(got[t], expected[key][t]) << key << " sample " << t;
          ++compared;
        }
      }
  }
  EXPECT_EQ(compared, expected.size());
}
