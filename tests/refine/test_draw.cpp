// snvc draw (pictures of ground truth / proposals / refined boxes) and snvc refine with the shipped default
// weights, on the bundled sample (tests/data/sample); snvc draw --video on the sample sequence.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>
#include <string>

namespace fs = std::filesystem;

namespace {

const fs::path kSample = fs::path(SNVC_SOURCE_DIR) / "tests" / "data" / "sample";

std::string snvc_binary() { return (fs::read_symlink("/proc/self/exe").parent_path() / "snvc").string(); }

std::string read_text(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

struct CliRun {
  int code;
  std::string output;
};

CliRun run(const std::string& args, const fs::path& log) {
  const int st = std::system((snvc_binary() + " " + args + " >'" + log.string() + "' 2>&1").c_str());
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, read_text(log)};
}

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("snvc_draw_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// Pixels close to a BGR colour.
int count_colour(const cv::Mat& img, cv::Vec3b c) {
  int n = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      if (std::abs(p[0] - c[0]) < 8 && std::abs(p[1] - c[1]) < 8 && std::abs(p[2] - c[2]) < 8) ++n;
    }
  return n;
}

}  // namespace

TEST(Draw, BirdsEyeViewAndLeftImageOfTheSample) {
  const fs::path out = temp_dir("ok");
  const CliRun r = run("draw --data '" + (kSample / "training").string() + "' --proposals '" +
                        (kSample / "proposals").string() + "' --out '" + (out / "pics").string() + "' --left 0",
                    out / "log.txt");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("drew 8 frames: 9 pictures"), std::string::npos) << r.output;
  const cv::Mat bev = cv::imread((out / "pics" / "000000_bev.png").string());
  ASSERT_FALSE(bev.empty());
  EXPECT_EQ(bev.cols, 600);        // 2 x 25 m x 12 px/m
  EXPECT_EQ(bev.rows, 60 * 12 + 40);
  EXPECT_GT(count_colour(bev, {60, 220, 60}), 100);  // ground truth, green
  EXPECT_GT(count_colour(bev, {0, 220, 255}), 100);  // proposals, yellow
  const cv::Mat left = cv::imread((out / "pics" / "000000_left.png").string());
  ASSERT_FALSE(left.empty());
  EXPECT_EQ(left.cols, 1242);
  EXPECT_GT(count_colour(left, {0, 220, 255}), 100);
  EXPECT_FALSE(fs::exists(out / "pics" / "000001_left.png"));
  fs::remove_all(out);
}

TEST(Draw, UsageAndInputErrors) {
  const fs::path out = temp_dir("bad");
  EXPECT_EQ(run("draw", out / "l.txt").code, 2);
  EXPECT_EQ(run("draw --data x --out y --bogus 1", out / "l.txt").code, 2);
  EXPECT_EQ(run("draw --data x --out y --range-x 1", out / "l.txt").code, 2);
  EXPECT_EQ(run("draw --help", out / "l.txt").code, 0);
  // A frame whose image is missing: exit 1, the message names the file, and no left picture of it exists.
  const fs::path data = out / "data";
  for (const char* d : {"image_2", "calib", "label_2"}) fs::create_directories(data / d);
  fs::copy_file(kSample / "training" / "calib" / "000000.txt", data / "calib" / "000000.txt");
  fs::copy_file(kSample / "training" / "label_2" / "000000.txt", data / "label_2" / "000000.txt");
  const CliRun r = run("draw --data '" + data.string() + "' --out '" + (out / "pics").string() + "'", out / "l.txt");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find((data / "image_2" / "000000.png").string()), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out / "pics" / "000000_left.png"));
  EXPECT_FALSE(fs::exists(out / "pics" / "000000_bev.png")) << "regression: the bird's-eye view was left behind";
  // A malformed label line is named by file and line.
  std::ofstream(data / "label_2" / "000000.txt") << "Car 0 0 0 1 2 3\n";
  const CliRun r2 = run("draw --data '" + data.string() + "' --out '" + (out / "pics").string() + "'", out / "l.txt");
  EXPECT_EQ(r2.code, 1);
  EXPECT_NE(r2.output.find("000000.txt:1"), std::string::npos) << r2.output;
  fs::remove_all(out);
}

// Without --weights and SNVC_WEIGHTS, snvc refine uses the shipped weights/snvc-va-tiny-synthetic.safetensors.
// The video of the bundled sample sequence: every frame, the image beside the bird's-eye view, the track colours
// in it; and its errors, which leave no file behind.
TEST(DrawVideo, TheSampleSequenceAsAnMp4) {
  const fs::path out = temp_dir("video");
  const std::string data = (fs::path(SNVC_SOURCE_DIR) / "tests" / "data" / "sample_sequence" / "training").string();
  const fs::path mp4 = out / "s.mp4";
  CliRun r = run("draw --video '" + mp4.string() + "' --data '" + data + "' --sequence 0000", out / "log.txt");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("20 frames at 10 fps, 133 tracked boxes"), std::string::npos) << r.output;
  cv::VideoCapture v(mp4.string());
  ASSERT_TRUE(v.isOpened());
  EXPECT_EQ(v.get(cv::CAP_PROP_FRAME_COUNT), 20);
  cv::Mat f;
  ASSERT_TRUE(v.read(f));
  EXPECT_EQ(f.size(), cv::Size(1242 + 600, 760));  // the image beside a 50 x 60 m view at 12 px/m (+40 px legend)
  int files = 0;
  for (const auto& e : fs::directory_iterator(out)) files += e.path().extension() != ".txt";
  EXPECT_EQ(files, 1);  // no temporary file left
  // Errors: not .mp4 (usage), no such sequence, a bad track line; no video written.
  r = run("draw --video '" + (out / "s.avi").string() + "' --data '" + data + "' --sequence 0000", out / "log.txt");
  EXPECT_EQ(r.code, 2) << r.output;
  r = run("draw --video '" + (out / "t.mp4").string() + "' --data '" + data + "' --sequence 0007", out / "log.txt");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("image_02/0007: folder not found"), std::string::npos) << r.output;
  std::ofstream(out / "bad.txt") << "0 1 Car 0 0 0 1 2 3 4 1 1 1 1 1 1 1\n0 x Car\n";
  r = run("draw --video '" + (out / "t.mp4").string() + "' --data '" + data + "' --sequence 0000 --tracks '" +
              (out / "bad.txt").string() + "'",
          out / "log.txt");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("bad.txt:2: a KITTI tracking line has 17 fields"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out / "t.mp4"));
  // An image whose name is not a frame number is named before any frame is drawn.
  const fs::path odd = out / "odd" / "image_02" / "0000";
  fs::create_directories(odd);
  fs::create_directories(out / "odd" / "calib");
  fs::copy_file(fs::path(data) / "image_02" / "0000" / "000000.png", odd / "000000.png");
  fs::copy_file(fs::path(data) / "image_02" / "0000" / "000000.png", odd / "first.png");
  fs::copy_file(fs::path(data) / "calib" / "0000.txt", out / "odd" / "calib" / "0000.txt");
  r = run("draw --video '" + (out / "t.mp4").string() + "' --data '" + (out / "odd").string() +
              "' --sequence 0000 --tracks '" + (fs::path(data) / "label_02" / "0000.txt").string() + "'",
          out / "log.txt");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("first.png: not a frame image (NNNNNN.png)"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out / "t.mp4"));
  fs::remove_all(out);
}

TEST(RefineDefaultWeights, ShippedWeightsRefineASampleFrame) {
  if (!fs::exists(fs::path(SNVC_SOURCE_DIR) / "weights" / "snvc-va-tiny-synthetic.safetensors"))
    GTEST_FAIL() << "weights/snvc-va-tiny-synthetic.safetensors is part of the repository";
  const fs::path out = temp_dir("default");
  std::ofstream(out / "split.txt") << "000000\n";
  ::unsetenv("SNVC_WEIGHTS");
  const CliRun r = run("refine --data '" + (kSample / "training").string() + "' --proposals '" +
                        (kSample / "proposals").string() + "' --out '" + (out / "refined").string() + "' --split '" +
                        (out / "split.txt").string() + "' --max-proposals-per-batch 8",
                    out / "log.txt");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("0 failed the filter"), std::string::npos) << r.output;
  const std::string in = read_text(kSample / "proposals" / "000000.txt");
  const std::string got = read_text(out / "refined" / "000000.txt");
  EXPECT_FALSE(got.empty());
  EXPECT_NE(in, got);
  fs::remove_all(out);
}
