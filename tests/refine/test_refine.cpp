// `snvc refine` end to end (the program itself, run as a child process): usage errors, strict parsing of
// broken inputs (each error names the file and line and leaves no output file behind), empty inputs, and a
// run on a small KITTI-layout sample whose every output line must parse with every unchanged field
// byte-identical to its input.
//
// Runs that reach the network use the random-weight parity fixture tiny_bn (tests/model/fixtures, written by
// /usr/bin/python3 tools/make_parity_fixtures.py; SNVC_FIXTURE_DIR overrides the folder).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <sstream>

#include "kitti/text.hpp"
#include "snvc/kitti/label.hpp"
#include "snvc/model/safetensors.hpp"
#include "snvc/refine/postprocess.hpp"

namespace fs = std::filesystem;
using namespace snvc;

namespace {

// A KITTI-format calibration with made-up, realistic numbers (fx 720, baseline 0.54 m), KITTI's layout.
constexpr const char* kCalib =
    "P0: 7.200000000000e+02 0.000000000000e+00 6.100000000000e+02 0.000000000000e+00 0.000000000000e+00 "
    "7.200000000000e+02 1.750000000000e+02 0.000000000000e+00 0.000000000000e+00 0.000000000000e+00 "
    "1.000000000000e+00 0.000000000000e+00\n"
    "P1: 7.200000000000e+02 0.000000000000e+00 6.100000000000e+02 -3.888000000000e+02 0.000000000000e+00 "
    "7.200000000000e+02 1.750000000000e+02 0.000000000000e+00 0.000000000000e+00 0.000000000000e+00 "
    "1.000000000000e+00 0.000000000000e+00\n"
    "P2: 7.200000000000e+02 0.000000000000e+00 6.100000000000e+02 4.400000000000e+01 0.000000000000e+00 "
    "7.200000000000e+02 1.750000000000e+02 2.000000000000e-01 0.000000000000e+00 0.000000000000e+00 "
    "1.000000000000e+00 3.000000000000e-03\n"
    "P3: 7.200000000000e+02 0.000000000000e+00 6.100000000000e+02 -3.450000000000e+02 0.000000000000e+00 "
    "7.200000000000e+02 1.750000000000e+02 2.000000000000e+00 0.000000000000e+00 0.000000000000e+00 "
    "1.000000000000e+00 4.000000000000e-03\n"
    "R0_rect: 1.000000000000e+00 0.000000000000e+00 0.000000000000e+00 0.000000000000e+00 1.000000000000e+00 "
    "0.000000000000e+00 0.000000000000e+00 0.000000000000e+00 1.000000000000e+00\n"
    "Tr_velo_to_cam: 0.000000000000e+00 -1.000000000000e+00 0.000000000000e+00 0.000000000000e+00 "
    "0.000000000000e+00 0.000000000000e+00 -1.000000000000e+00 -8.000000000000e-02 1.000000000000e+00 "
    "0.000000000000e+00 0.000000000000e+00 -2.700000000000e-01\n"
    "Tr_imu_to_velo: 1.000000000000e+00 0.000000000000e+00 0.000000000000e+00 0.000000000000e+00 "
    "0.000000000000e+00 1.000000000000e+00 0.000000000000e+00 0.000000000000e+00 0.000000000000e+00 "
    "0.000000000000e+00 1.000000000000e+00 0.000000000000e+00\n\n";

std::string fixture_dir() {
  if (const char* d = std::getenv("SNVC_FIXTURE_DIR")) return d;
  return std::string(SNVC_SOURCE_DIR) + "/tests/model/fixtures";
}
std::string tiny_weights() { return fixture_dir() + "/tiny_bn.weights.safetensors"; }

std::string snvc_binary() { return (fs::read_symlink("/proc/self/exe").parent_path() / "snvc").string(); }

void write_text(const fs::path& p, const std::string& s) {
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << s;
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct Result {
  int code = -1;
  std::string out, err;
};

// A KITTI-layout sample in a fresh temporary folder: root/data/{image_2,image_3,calib}, root/props, root/out.
struct Sample {
  fs::path root;
  explicit Sample(const std::string& name) {
    root = fs::temp_directory_path() / ("snvc_refine_" + std::to_string(::getpid()) + "_" + name);
    fs::remove_all(root);
    fs::create_directories(root / "props");
  }
  ~Sample() { fs::remove_all(root); }
  fs::path data() const { return root / "data"; }
  fs::path props() const { return root / "props"; }
  fs::path out() const { return root / "out"; }

  void add_frame(const std::string& id, int seed, int w = 1242, int h = 375, int right_w = -1) {
    write_text(data() / "calib" / (id + ".txt"), kCalib);
    fs::create_directories(data() / "image_2"), fs::create_directories(data() / "image_3");
    std::mt19937 rng(seed);
    for (int v = 0; v < 2; ++v) {
      const int ww = v == 1 && right_w > 0 ? right_w : w;
      cv::Mat img(h, ww, CV_8UC3);
      std::uniform_int_distribution<int> noise(0, 24);
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < ww; ++x)
          img.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uint8_t>((x * 3 + seed) % 200 + noise(rng)),
                                              static_cast<uint8_t>((y * 5) % 200 + noise(rng)),
                                              static_cast<uint8_t>(((x + y) / 4) % 200 + noise(rng)));
      cv::imwrite((data() / (v ? "image_3" : "image_2") / (id + ".png")).string(), img);
    }
  }
  void proposals(const std::string& id, const std::string& text) const {
    write_text(props() / (id + ".txt"), text);
  }

  Result run(const std::string& extra, const std::string& weights = tiny_weights()) const {
    const fs::path so = root / "stdout.txt", se = root / "stderr.txt";
    std::string cmd = snvc_binary() + " refine --data '" + data().string() + "' --proposals '" +
                      props().string() + "' --out '" + out().string() + "'";
    if (!weights.empty()) cmd += " --weights '" + weights + "'";
    cmd += " " + extra + " >'" + so.string() + "' 2>'" + se.string() + "'";
    const int st = std::system(cmd.c_str());
    Result r;
    r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    r.out = read_text(so), r.err = read_text(se);
    return r;
  }
  size_t output_files() const {
    if (!fs::exists(out())) return 0;
    return static_cast<size_t>(std::distance(fs::directory_iterator(out()), fs::directory_iterator()));
  }
};

// Proposal lines (KITTI label format, score last). Near, far, rotated, a Van, a 15-field line.
const std::vector<std::string> kCars = {
    "Car 0.00 0 -1.58 560.10 170.20 700.40 260.80 1.52 1.63 3.88 -0.85 1.72 14.60 -1.63 0.9731",
    "Car 0.00 1 1.25 820.00 168.00 960.50 240.10 1.47 1.60 4.21 6.10 1.65 21.30 1.52 0.8804",
    "Van 0.12 0 -0.40 300.00 150.00 420.00 250.00 2.10 1.90 5.10 -9.40 1.80 25.00 -0.75 0.6620",
    "Car 0.00 2 0.31 640.00 172.00 700.00 205.00 1.40 1.55 3.70 2.00 1.70 38.00 0.36",
};

bool weights_present() { return fs::exists(tiny_weights()); }
#define REQUIRE_WEIGHTS()                                                           \
  ASSERT_TRUE(weights_present())                                                    \
      << "missing " << tiny_weights()                                               \
      << " (generate with: /usr/bin/python3 tools/make_parity_fixtures.py, or set " \
         "SNVC_FIXTURE_DIR)"

// tiny_bn with the last part-map conv scaled down so that the raw maps pass the filter (random weights give
// values far outside [-1, 2]) and the registration path runs; written once per test process.
std::string filter_passing_weights() {
  static std::string path;
  if (!path.empty()) return path;
  auto st = model::SafeTensors::read(tiny_weights());
  std::map<std::string, model::NamedTensor> t;
  for (const auto& [name, info] : st.tensors()) {
    auto v = st.floats(name);
    if (name == "hm2.weight")
      for (auto& x : v) x *= 1e-3f;
    t[name] = model::NamedTensor{info.shape, std::move(v)};
  }
  path = (fs::temp_directory_path() / ("snvc_refine_" + std::to_string(::getpid()) + "_weights.safetensors"))
             .string();
  model::write_safetensors(path, t, st.metadata());
  return path;
}

struct WeightsCleanup : ::testing::Environment {
  void TearDown() override {
    fs::remove(fs::temp_directory_path() /
               ("snvc_refine_" + std::to_string(::getpid()) + "_weights.safetensors"));
  }
};
const auto* kCleanup = ::testing::AddGlobalTestEnvironment(new WeightsCleanup);

void expect_error(const Sample& s, const Result& r, const std::string& needle) {
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << "stderr: " << r.err << "\nexpected: " << needle;
  EXPECT_EQ(s.output_files(), 0u) << "an output file was left behind";
}

// Every output line parses; unchanged fields are byte-identical to the input's; an unrefined line is the
// input line itself; a refined line has alpha consistent with its x, z, ry. Counts the refined lines.
void check_output(const fs::path& in_path, const fs::path& out_file, int& refined) {
  const auto in_lines = kitti::detail::read_lines(in_path.string());
  std::vector<std::vector<std::string>> in;
  std::vector<std::string> in_raw;
  for (const auto& l : in_lines) {
    auto t = kitti::detail::split_ws(l);
    if (t.empty()) continue;
    in.push_back(t);
    std::string raw = l;
    while (!raw.empty() && (raw.back() == ' ' || raw.back() == '\r')) raw.pop_back();
    in_raw.push_back(raw);
  }
  const std::string out_path = out_file.string();
  const std::string text = read_text(out_path);
  ASSERT_FALSE(text.empty());
  EXPECT_EQ(text.back(), '\n');
  const auto out_lines = kitti::detail::read_lines(out_path);
  ASSERT_EQ(out_lines.size(), in.size()) << out_path;
  for (size_t i = 0; i < in.size(); ++i) {
    SCOPED_TRACE(out_path + " line " + std::to_string(i + 1));
    const auto o = kitti::parse_label_line(out_lines[i], out_path, static_cast<int>(i + 1));
    const auto t = kitti::detail::split_ws(out_lines[i]);
    ASSERT_EQ(t.size(), in[i].size());
    for (size_t k : {0, 1, 2, 4, 5, 6, 7, 8, 9, 10, 12, 15})
      if (k < t.size()) {
        EXPECT_EQ(t[k], in[i][k]) << "field " << k;
      }
    const bool changed = t[3] != in[i][3] || t[11] != in[i][11] || t[13] != in[i][13] || t[14] != in[i][14];
    if (!changed) {
      EXPECT_EQ(out_lines[i], in_raw[i]) << "an unrefined line must be copied unchanged";
      continue;
    }
    ++refined;
    EXPECT_TRUE(in[i][0] == "Car" || in[i][0] == "Van");
    EXPECT_EQ(out_lines[i].find("  "), std::string::npos);
    EXPECT_NEAR(o.alpha, refine::alpha_of(o.x, o.z, o.ry), 2e-6);
    const auto in_obj = kitti::parse_label_line(in_raw[i], "input", 1);
    EXPECT_LT(std::hypot(o.x - in_obj.x, o.z - in_obj.z), 3.5);  // within the RoI's reach
  }
}

}  // namespace

TEST(RefineCli, UsageErrorsExitWithTwo) {
  Sample s("usage");
  const std::string bin = snvc_binary();
  auto code = [&](const std::string& args) {
    const int st = std::system((bin + " refine " + args + " >/dev/null 2>&1").c_str());
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  };
  EXPECT_EQ(code(""), 2);
  EXPECT_EQ(code("--bogus"), 2);
  EXPECT_EQ(code("--data"), 2);
  EXPECT_EQ(code("--data a --proposals b --out c --weights w --parts some"), 2);
  EXPECT_EQ(code("--data a --proposals b --out c --weights w --max-proposals-per-batch 0"), 2);
  EXPECT_EQ(code("--data a --proposals b --out c --weights w --min-score x"), 2);
  EXPECT_EQ(code("--data a --proposals b --out b --weights w"), 2);
  EXPECT_EQ(code("--help"), 0);
  // Without --weights the default comes from SNVC_WEIGHTS (then the shipped file); a missing one is a usage error.
  const std::string missing = (s.root / "no-such.safetensors").string();
  ::setenv("SNVC_WEIGHTS", missing.c_str(), 1);
  const Result r = s.run("", "");
  ::unsetenv("SNVC_WEIGHTS");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find(missing + " (from SNVC_WEIGHTS) does not exist"), std::string::npos) << r.err;
  EXPECT_EQ(s.output_files(), 0u);
}

TEST(RefineErrors, MalformedProposalsNameFileAndLine) {
  Sample s("parse");
  s.add_frame("000001", 1, 320, 96);
  const std::string good = kCars[0] + "\n";
  struct Case {
    std::string line, needle;
  };
  const std::vector<Case> cases = {
      {"Car 0.00 0 -1.58 560.10 170.20 700.40 260.80 1.52 1.63 3.88 -0.85 1.72 14.60", "has 15 fields"},
      {"Car 0.00 0 -1.58 560.10 170.20 700.40 260.80 1.52 1.63 3.88 abc 1.72 14.60 -1.63 0.9",
       "x: 'abc' is not a"},
      {"Car 0.00 0 -1.58 560.10 170.20 700.40 260.80 1.52 1.63 3.88 -0.85 nan 14.60 -1.63 0.9",
       "y: 'nan' is not a"},
      {"Car 0.00 0 -1.58 560.10 170.20 700.40 260.80 1.52 1.63 3.88 -0.85 1.72 inf -1.63 0.9",
       "z: 'inf' is not a"},
      {"Car 0.00 0 -1.58 560.10 170.20 700.40 260.80 1.52 -1.63 3.88 -0.85 1.72 14.60 -1.63 0.9",
       "width must be positive"},
      {"Car 0.00 0 -1.58 560.10 170.20 700.40 260.80 0 1.63 3.88 -0.85 1.72 14.60 -1.63 0.9",
       "height must be positive"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.line);
    s.proposals("000001", good + c.line + "\n");
    expect_error(s, s.run("", "/nonexistent/weights.safetensors"), "000001.txt:2: ");
    expect_error(s, s.run("", "/nonexistent/weights.safetensors"), c.needle);
  }
  // All bad lines of a file in one error, each named, before the weights are read.
  std::string all = good;
  for (const auto& c : cases) all += c.line + "\n";
  s.proposals("000001", all);
  for (const auto& c : cases) expect_error(s, s.run("", "/nonexistent/weights.safetensors"), c.needle);
  for (int ln = 2; ln <= 7; ++ln)
    expect_error(s, s.run("", "/nonexistent/weights.safetensors"), "000001.txt:" + std::to_string(ln) + ": ");
  expect_error(s, s.run("", "/nonexistent/weights.safetensors"), "(6 problems in ");
  // A DontCare line carries -1 dimensions and must be accepted (it is copied through, not refined).
  s.proposals("000001", "DontCare -1 -1 -10 579.44 175.79 595.04 188.10 -1 -1 -1 -1000 -1000 -1000 -10\n");
  expect_error(s, s.run("", "/nonexistent/weights.safetensors"), "/nonexistent/weights.safetensors");
}

TEST(RefineErrors, MissingOrBrokenFrameFiles) {
  Sample s("frames");
  s.add_frame("000001", 1, 320, 96);
  s.proposals("000001", kCars[0] + "\n");
  const std::string nw = "/nonexistent/weights.safetensors";
  fs::remove(s.data() / "image_3" / "000001.png");
  expect_error(s, s.run("", nw), "image_3/000001.png: image not found");
  s.add_frame("000001", 1, 320, 96);
  fs::remove(s.data() / "calib" / "000001.txt");
  expect_error(s, s.run("", nw), "calib/000001.txt: calibration not found");
  write_text(s.data() / "calib" / "000001.txt", "P0: 1 2 3\n");
  expect_error(s, s.run("", nw), "calib/000001.txt:1: ");
  s.add_frame("000001", 1, 320, 96, 322);
  expect_error(s, s.run("", nw), "left and right images differ in size (320x96 vs 322x96)");
  s.add_frame("000001", 1, 320, 96);
  write_text(s.root / "split.txt", "000001\n000002 000003\n");
  expect_error(s, s.run("--split '" + (s.root / "split.txt").string() + "'", nw),
               "split.txt:2: expected one frame id");
  fs::remove_all(s.data() / "image_2");
  expect_error(s, s.run("", nw), "image_2: folder not found");
}

TEST(RefineErrors, BrokenWeights) {
  REQUIRE_WEIGHTS();
  Sample s("weights");
  s.add_frame("000001", 1, 320, 96);
  s.proposals("000001", kCars[0] + "\n");
  // Truncated file.
  const std::string all = read_text(tiny_weights());
  const fs::path trunc = s.root / "truncated.safetensors";
  write_text(trunc, all.substr(0, all.size() / 2));
  expect_error(s, s.run("", trunc.string()), "truncated.safetensors");
  // Config that does not match the tensors (HRNet width 16 -> 24): the first mismatching tensor is named.
  auto st = model::SafeTensors::read(tiny_weights());
  auto meta = st.metadata();
  auto cfg = nlohmann::json::parse(meta.at("snvc_config"));
  cfg["hrnet_width"] = 24;
  meta["snvc_config"] = cfg.dump();
  std::map<std::string, model::NamedTensor> t;
  for (const auto& [name, info] : st.tensors()) t[name] = model::NamedTensor{info.shape, st.floats(name)};
  const fs::path mism = s.root / "mismatch.safetensors";
  model::write_safetensors(mism.string(), t, meta);
  const Result r = s.run("", mism.string());
  expect_error(s, r, "mismatch.safetensors: tensor '");
  EXPECT_NE(r.err.find("do not fit their config"), std::string::npos) << r.err;
  // A valid model config with fewer than 9 parts cannot be registered (the network itself could run it).
  cfg["hrnet_width"] = 16;
  cfg["num_parts"] = 5;
  meta["snvc_config"] = cfg.dump();
  const fs::path parts = s.root / "five_parts.safetensors";
  model::write_safetensors(parts.string(), t, meta);
  expect_error(s, s.run("", parts.string()), "five_parts.safetensors: the model predicts 5 parts");
}

// A PNG with a valid header but its data cut off is reported before anything is written and before the weights are
// read (the garbage weight file given here would be the error otherwise): every image is decoded up front.
TEST(RefineErrors, ImageThatFailsToDecodeIsReportedBeforeTheNetwork) {
  Sample s("midrun");
  s.add_frame("000001", 1);
  s.add_frame("000002", 2);
  s.proposals("000001", kCars[0] + "\n");
  s.proposals("000002", kCars[1] + "\n");
  const fs::path img = s.data() / "image_2" / "000002.png";
  write_text(img, read_text(img).substr(0, 60));
  const fs::path garbage = s.root / "garbage.safetensors";
  write_text(garbage, "not a weight file");
  expect_error(s, s.run("--max-proposals-per-batch 1", garbage.string()), "image_2/000002.png: cannot decode the PNG image");
}

TEST(RefineRun, EmptyProposalFileAndFrameWithoutProposals) {
  REQUIRE_WEIGHTS();
  Sample s("empty");
  s.add_frame("000001", 1, 320, 96);
  s.proposals("000001", "");
  s.proposals("000002", "\r\n  \n");
  s.proposals("000003",
              "Pedestrian 0.00 0 0.50 100.00 120.00 140.00 200.00 1.70 0.60 0.80 1.00 1.70 9.00 0.40\n"
              "DontCare -1 -1 -10 579.44 175.79 595.04 188.10 -1 -1 -1 -1000 -1000 -1000 -10 \r\n");
  write_text(s.root / "split.txt", "000001\n000002\n000003\n000004\n");
  const Result r = s.run("--split '" + (s.root / "split.txt").string() + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* id : {"000001", "000002", "000004"})
    EXPECT_EQ(read_text(s.out() / (std::string(id) + ".txt")), "") << id;
  EXPECT_EQ(read_text(s.out() / "000003.txt"),
            "Pedestrian 0.00 0 0.50 100.00 120.00 140.00 200.00 1.70 0.60 0.80 1.00 1.70 9.00 0.40\n"
            "DontCare -1 -1 -10 579.44 175.79 595.04 188.10 -1 -1 -1 -1000 -1000 -1000 -10\n");
  EXPECT_NE(r.out.find("refined 4 frames: 0 proposals refined"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("2 skipped"), std::string::npos) << r.out;
}

// Every output line parses; unchanged fields byte-identical; refined lines consistent (alpha from x, z, ry).
TEST(RefineRun, EndToEndOnASmallKittiSample) {
  REQUIRE_WEIGHTS();
  Sample s("e2e");
  s.add_frame("000001", 1);
  s.add_frame("000002", 2);
  s.add_frame("000003", 3);
  // CRLF, extra spaces, blank trailing lines; classes not selected; behind the camera; outside the image.
  const std::string behind =
      "Car 0.00 0 0.00 600.00 150.00 700.00 250.00 1.50 1.60 3.90 0.50 1.60 1.20 0.00 0.5000";
  const std::string outside =
      "Car 0.00 0 0.00 0.00 0.00 10.00 10.00 1.50 1.60 3.90 -90.00 1.60 20.00 0.00 0.4000";
  const std::string ped =
      "Pedestrian 0.00 0 0.50 100.00 120.00 140.00 200.00 1.70 0.60 0.80 1.00 1.70 9.00 0.40 0.7700";
  s.proposals("000001", kCars[0] + "\r\n" + ped + "\r\n  " + kCars[1] + "   \r\n\r\n\r\n");
  s.proposals("000002", behind + "\n" + kCars[2] + "\n" + outside + "\n");
  s.proposals(
      "000003",
      kCars[3] + "\n" + "DontCare -1 -1 -10 579.44 175.79 595.04 188.10 -1 -1 -1 -1000 -1000 -1000 -10\n");
  const std::string weights = filter_passing_weights();
  const Result r = s.run("--max-proposals-per-batch 3 --dump '" + (s.root / "dump").string() + "'", weights);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(
      r.out.find(
          "refined 3 frames: 4 proposals refined, 2 passed through (0 failed the filter, 2 behind a camera "
          "or outside an image), 2 skipped"),
      std::string::npos)
      << r.out;
  EXPECT_NE(r.err.find("000002.txt:1: Car proposal behind the camera (left view): copied through unchanged"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("000002.txt:3: Car proposal outside the image (left view)"), std::string::npos)
      << r.err;

  int refined = 0;
  for (const char* id : {"000001", "000002", "000003"})
    check_output(s.props() / (std::string(id) + ".txt"), s.out() / (std::string(id) + ".txt"), refined);
  EXPECT_EQ(refined, 4);
  size_t pngs = 0;
  for (const auto& e : fs::directory_iterator(s.root / "dump")) {
    EXPECT_FALSE(cv::imread(e.path().string()).empty()) << e.path();
    ++pngs;
  }
  EXPECT_EQ(pngs, 4u * 3u);

  // Batching across frames must not change anything: one proposal per batch gives the same files.
  const std::string first[3] = {read_text(s.out() / "000001.txt"), read_text(s.out() / "000002.txt"),
                                read_text(s.out() / "000003.txt")};
  const Result r1 = s.run("--max-proposals-per-batch 1", weights);
  ASSERT_EQ(r1.code, 0) << r1.err;
  EXPECT_EQ(read_text(s.out() / "000001.txt"), first[0]);
  EXPECT_EQ(read_text(s.out() / "000002.txt"), first[1]);
  EXPECT_EQ(read_text(s.out() / "000003.txt"), first[2]);

  // --parts center keeps ry (its token too); --classes Van refines only the Van; --min-score skips low
  // scores.
  const Result rc = s.run("--parts center --classes Van", weights);
  ASSERT_EQ(rc.code, 0) << rc.err;
  const auto van = kitti::detail::split_ws(kitti::detail::read_lines((s.out() / "000002.txt").string())[1]);
  EXPECT_EQ(van[14], "-0.75");
  EXPECT_NE(van[11], "-9.40");
  EXPECT_EQ(read_text(s.out() / "000001.txt").find(kCars[0]), 0u);
  const Result rs = s.run("--min-score 0.9", weights);
  ASSERT_EQ(rs.code, 0) << rs.err;
  EXPECT_NE(rs.out.find("2 proposals refined"), std::string::npos) << rs.out;
}

// An unusable --out was found only after the weights were read and the network built (15-50 s), as a raw
// "filesystem error"; now it is an error naming the folder before the weight file is even opened (so a missing
// weight file does not mask it).
TEST(RefineErrors, UnusableOutputIsReportedBeforeTheWeightsAreRead) {
  Sample s("badout");
  s.add_frame("000001", 1);
  s.proposals("000001", kCars[0] + "\n");
  write_text(s.out(), "not a folder");
  const Result r = s.run("", "/nonexistent/weights.safetensors");
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find(s.out().string() + ": exists and is not a folder"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("filesystem error"), std::string::npos) << r.err;
  fs::remove(s.out());
  // A frame id so long that <id>.txt plus the temporary suffix passes the file system's 255 bytes.
  const std::string id(246, '7');
  s.add_frame(id, 2);
  s.proposals(id, kCars[0] + "\n");
  const Result r2 = s.run("", "/nonexistent/weights.safetensors");
  EXPECT_EQ(r2.code, 1) << r2.err;
  EXPECT_NE(r2.err.find("an output file name would have 250 characters"), std::string::npos) << r2.err;
  EXPECT_FALSE(fs::exists(s.out() / (id + ".txt")));
}

// Regressions: rotation_y = 1e30 hung snvc refine (wrap_pi's loop), and x = z = 1e308 aborted the whole run
// ("crop affine: the projected points have no extent", no file, no line) instead of copying that line through.
TEST(RefineRun, HugeCoordinatesAreCopiedThroughAndHugeAnglesWrapped) {
  REQUIRE_WEIGHTS();
  Sample s("huge");
  s.add_frame("000001", 1);
  const std::string far = "Car 0.00 0 0.00 600.00 150.00 700.00 250.00 1.50 1.60 3.90 1e308 1.60 1e308 0.00 0.5000";
  const std::string spun = "Car 0.00 0 -1.58 560.10 170.20 700.40 260.80 1.52 1.63 3.88 -0.85 1.72 14.60 1e30 0.9731";
  s.proposals("000001", far + "\n" + spun + "\n");
  const Result r = s.run("", filter_passing_weights());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("000001.txt:1: Car proposal not projectable"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("1 proposals refined, 1 passed through"), std::string::npos) << r.out;
  const auto lines = kitti::detail::read_lines((s.out() / "000001.txt").string());
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0], far);
  const auto t = kitti::detail::split_ws(lines[1]);
  ASSERT_EQ(t.size(), 16u) << lines[1];
  EXPECT_LE(std::fabs(std::stod(t[14])), M_PI + 0.005) << lines[1];
}

// The bundled synthetic sample (tests/data/sample, KITTI layout with ImageSets): its labels of the first
// validation frame as proposals.
TEST(RefineRun, BundledSampleFrame) {
  const fs::path sample = fs::path(SNVC_SOURCE_DIR) / "tests" / "data" / "sample";
  if (!fs::exists(sample / "ImageSets" / "val.txt"))
    GTEST_SKIP() << "no bundled sample at " << sample << " (tests/data/sample, written by snvc-synth, is part of the repository)";
  REQUIRE_WEIGHTS();
  const auto ids = kitti::detail::split_ws(read_text(sample / "ImageSets" / "val.txt"));
  ASSERT_FALSE(ids.empty());
  Sample s("bundled");
  fs::copy_file(sample / "training" / "label_2" / (ids[0] + ".txt"), s.props() / (ids[0] + ".txt"));
  write_text(s.root / "split.txt", ids[0] + "\n");
  const std::string cmd = snvc_binary() + " refine --data '" + (sample / "training").string() + "' --proposals '" +
                          s.props().string() + "' --out '" + s.out().string() + "' --weights '" +
                          filter_passing_weights() + "' --split '" + (s.root / "split.txt").string() +
                          "' --max-proposals-per-batch 8 >'" + (s.root / "o.txt").string() + "' 2>&1";
  const int st = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << read_text(s.root / "o.txt");
  int refined = 0;
  check_output(s.props() / (ids[0] + ".txt"), s.out() / (ids[0] + ".txt"), refined);
  EXPECT_GT(refined, 0) << read_text(s.root / "o.txt");
}
