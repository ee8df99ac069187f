// snvc eval's inputs and outputs: loading label folders and split files (with errors naming file and line),
// the table, the JSON document and the plots.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "snvc/error.hpp"
#include "snvc/eval/kitti_eval.hpp"
#include "snvc/eval/report.hpp"

namespace fs = std::filesystem;
using namespace snvc::eval;

namespace {

const char* kCar = "Car 0.00 0 -1.58 587.01 173.33 614.12 200.12 1.65 1.67 3.64 -0.65 1.71 46.70 -1.59";
const char* kVan = "Van 0.00 0 -1.85 733.06 182.54 934.34 317.95 1.95 1.79 4.50 2.73 1.60 9.79 -1.58";
const char* kDontCare = "DontCare -1 -1 -10 503.89 169.71 590.61 190.13 -1 -1 -1 -1000 -1000 -1000 -10";

struct TempDir {
  fs::path root;
  TempDir() {
    root = fs::temp_directory_path() / ("snvc_eval_io_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root);
    fs::create_directories(root / "gt");
    fs::create_directories(root / "det");
  }
  ~TempDir() { fs::remove_all(root); }
  std::string gt() const { return (root / "gt").string(); }
  std::string det() const { return (root / "det").string(); }
  void write(const std::string& rel, const std::string& text) const {
    std::ofstream(root / rel, std::ios::binary) << text;
  }
};

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const snvc::Error& e) {
    return e.what();
  }
  return "";
}

std::string with_score(const char* line, const char* score) { return std::string(line) + " " + score; }

}  // namespace

TEST(LoadFrames, GroundTruthFilesDefineTheFrames) {
  TempDir t;
  t.write("gt/000000.txt", std::string(kCar) + "\n" + kDontCare + "\n");
  t.write("gt/000001.txt", std::string(kVan) + "\r\n\r\n");
  t.write("gt/000002.txt", "");
  t.write("gt/notes.md", "not a label file");
  t.write("det/000000.txt", with_score(kCar, "0.9") + "\n" + with_score(kVan, "0.25") + "\n");
  t.write("det/000002.txt", "\n");
  const auto frames = load_frames(t.gt(), t.det());
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[0].id, "000000");
  EXPECT_EQ(frames[0].gt.size(), 2u);
  EXPECT_EQ(frames[0].det.size(), 2u);
  EXPECT_DOUBLE_EQ(*frames[0].det[1].score, 0.25);
  EXPECT_EQ(frames[1].id, "000001");  // no detection file: no detections
  EXPECT_EQ(frames[1].gt.size(), 1u);
  EXPECT_TRUE(frames[1].det.empty());
  EXPECT_TRUE(frames[2].gt.empty());
}

TEST(LoadFrames, SplitSelectsFrames) {
  TempDir t;
  for (const char* id : {"000000", "000001", "000002"})
    t.write(std::string("gt/") + id + ".txt", std::string(kCar) + "\n");
  t.write("det/000001.txt", with_score(kCar, "0.5") + "\n");
  t.write("det/000002.txt", with_score(kCar, "0.5") + "\n");  // outside the split: not evaluated
  t.write("val.txt", "000002\n\n000000\n");
  const auto frames = load_frames(t.gt(), t.det(), (t.root / "val.txt").string());
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].id, "000000");
  EXPECT_TRUE(frames[0].det.empty());
  EXPECT_EQ(frames[1].id, "000002");
  EXPECT_EQ(frames[1].det.size(), 1u);
}

TEST(LoadFrames, ErrorsNameFileAndLine) {
  TempDir t;
  t.write("gt/000000.txt", std::string(kCar) + "\n");
  // A detection file without ground truth.
  t.write("det/000007.txt", with_score(kCar, "0.5") + "\n");
  std::string e = error_of([&] { load_frames(t.gt(), t.det()); });
  EXPECT_NE(e.find("000007.txt"), std::string::npos) << e;
  EXPECT_NE(e.find("without a ground truth file"), std::string::npos) << e;
  fs::remove(t.root / "det/000007.txt");

  // Detections need the score (16 fields).
  t.write("det/000000.txt", with_score(kCar, "0.5") + "\n" + kCar + "\n");
  e = error_of([&] { load_frames(t.gt(), t.det()); });
  EXPECT_NE(e.find("det/000000.txt:2: a detection needs a score"), std::string::npos) << e;

  // Ground truth with a score, a bad number, a wrong field count.
  t.write("det/000000.txt", "");
  t.write("gt/000000.txt", std::string(kCar) + "\n\n" + with_score(kCar, "0.5") + "\n");
  e = error_of([&] { load_frames(t.gt(), t.det()); });
  EXPECT_NE(e.find("gt/000000.txt:3: ground truth has 15 fields, found 16"), std::string::npos) << e;
  t.write("gt/000000.txt",
          "Car 0.00 0 -1.58 587.01 173.33 61x.12 200.12 1.65 1.67 3.64 -0.65 1.71 46.70 -1.59\n");
  e = error_of([&] { load_frames(t.gt(), t.det()); });
  EXPECT_NE(e.find("gt/000000.txt:1: bbox right: '61x.12'"), std::string::npos) << e;
  t.write("gt/000000.txt", std::string(kCar) + "\nCar 0 0 0 1 2 3\n");
  e = error_of([&] { load_frames(t.gt(), t.det()); });
  EXPECT_NE(e.find("gt/000000.txt:2:"), std::string::npos) << e;
  t.write("gt/000000.txt", std::string(kCar) + "\n");

  // Split files: unknown frame, duplicate, two tokens on a line; missing folders.
  t.write("split.txt", "000000\n000009\n");
  e = error_of([&] { load_frames(t.gt(), t.det(), (t.root / "split.txt").string()); });
  EXPECT_NE(e.find("split.txt:2: frame '000009' has no ground truth file"), std::string::npos) << e;
  t.write("split.txt", "000000\n000000\n");
  e = error_of([&] { load_frames(t.gt(), t.det(), (t.root / "split.txt").string()); });
  EXPECT_NE(e.find("split.txt:2: frame '000000' listed twice"), std::string::npos) << e;
  t.write("split.txt", "000000 000001\n");
  e = error_of([&] { load_frames(t.gt(), t.det(), (t.root / "split.txt").string()); });
  EXPECT_NE(e.find("split.txt:1: expected one frame id"), std::string::npos) << e;
  e = error_of([&] { load_frames(t.gt(), (t.root / "nowhere").string()); });
  EXPECT_NE(e.find("nowhere: detection folder does not exist"), std::string::npos) << e;
  e = error_of([&] { load_frames(t.gt(), t.det(), (t.root / "missing.txt").string()); });
  EXPECT_NE(e.find("missing.txt: cannot open file"), std::string::npos) << e;
  fs::remove(t.root / "gt/000000.txt");
  fs::remove(t.root / "det/000000.txt");
  e = error_of([&] { load_frames(t.gt(), t.det()); });
  EXPECT_NE(e.find("no ground truth files"), std::string::npos) << e;
}

TEST(Report, TableJsonAndPlots) {
  // One Car ground truth detected exactly; no Pedestrian detections.
  TempDir t;
  t.write("gt/000000.txt", std::string(kCar) + "\n" + kDontCare + "\n");
  t.write("det/000000.txt", with_score(kCar, "0.9") + "\n");
  const auto frames = load_frames(t.gt(), t.det());
  const auto r = evaluate(frames, {"Car", "Pedestrian"});

  // The car is 26.79 px tall: moderate and hard, not easy. One exact detection -> R11 = 100/11 = 9.09.
  const std::string table = format_table(r);
  EXPECT_NE(table.find("1 frames"), std::string::npos) << table;
  EXPECT_NE(table.find("valid ground truth: easy 0, moderate 1, hard 1"), std::string::npos) << table;
  EXPECT_NE(table.find("  3D       |     0.00     9.09     9.09 |     0.00     0.00     0.00"),
            std::string::npos)
      << table;
  EXPECT_NE(table.find("Pedestrian: not evaluated (no Pedestrian detections)"), std::string::npos) << table;

  const auto j = nlohmann::json::parse(format_json(r, t.gt(), t.det(), ""));
  EXPECT_EQ(j["frames"], 1);
  EXPECT_TRUE(j["split"].is_null());
  const auto& car = j["classes"]["Car"];
  EXPECT_EQ(car["valid_ground_truth"]["moderate"], 1);
  for (const char* m : {"2d", "aos", "bev", "3d"}) {
    ASSERT_TRUE(car["metrics"][m]["evaluated"].get<bool>()) << m;
    EXPECT_DOUBLE_EQ(car["metrics"][m]["ap_r11"]["moderate"].get<double>(), 100.0 / 11) << m;
    EXPECT_EQ(car["metrics"][m]["ap_r40"]["hard"].get<double>(), 0.0) << m;
  }
  EXPECT_EQ(car["metrics"]["2d"]["precision"]["moderate"].size(), 41u);
  EXPECT_EQ(car["metrics"]["aos"]["orientation_similarity"]["moderate"][0], 1.0);
  EXPECT_EQ(car["metrics"]["3d"]["score_thresholds"]["hard"][0], 0.9);
  EXPECT_FALSE(j["classes"]["Pedestrian"]["metrics"]["bev"]["evaluated"].get<bool>());

  const std::string plots = (t.root / "plots" / "deeper").string();
  const auto files = write_plots(r, plots);
  ASSERT_EQ(files.size(), 8u);  // Car: 4 kinds x (txt + png); Pedestrian: none
  const cv::Mat img = cv::imread(plots + "/car_detection_3d.png");
  EXPECT_FALSE(img.empty());
  std::ifstream txt(plots + "/car_orientation.txt");
  int lines = 0;
  std::string first, s;
  while (std::getline(txt, s)) {
    if (lines == 0) first = s;
    ++lines;
  }
  EXPECT_EQ(lines, 41);
  EXPECT_EQ(first, "0.000000 0.000000 1.000000 1.000000");  // recall 0: easy empty, moderate/hard 1
}
