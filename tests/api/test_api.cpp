// The public API (include/snvc/snvc.hpp) on the bundled sample with the shipped weights: the same boxes as the
// folder commands built on it (snvc refine, snvc detect), every image form giving the same result, errors naming
// their cause, and separate objects running concurrently.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <thread>

#include "common/error_of.hpp"
#include "snvc/snvc.hpp"

namespace fs = std::filesystem;

namespace {

const std::string kSample = std::string(SNVC_SOURCE_DIR) + "/tests/data/sample/training";
const std::string kWeights = std::string(SNVC_SOURCE_DIR) + "/weights/";
const std::string kVa = kWeights + "snvc-va-tiny-synthetic.safetensors";
const std::string kM = kWeights + "snvc-m-tiny-synthetic.safetensors";
const std::string kVs = kWeights + "snvc-vs-tiny-synthetic.safetensors";

std::string snvc_binary() { return (fs::read_symlink("/proc/self/exe").parent_path() / "snvc").string(); }

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("snvc_api_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

int run_snvc(const std::string& args, const fs::path& log) {
  const int st = std::system((snvc_binary() + " " + args + " >'" + log.string() + "' 2>&1").c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

struct Frame {
  cv::Mat left, right;
  snvc::Calibration calib;
  std::vector<snvc::Box> proposals;  // the frame's cars, moved 0.3 m in x and -0.4 m in z, and one behind the camera
};

const Frame& frame() {
  static const Frame f = [] {
    Frame f;
    f.left = cv::imread(kSample + "/image_2/000000.png");
    f.right = cv::imread(kSample + "/image_3/000000.png");
    f.calib = snvc::kitti::read_calib_file(kSample + "/calib/000000.txt");
    for (auto o : snvc::kitti::read_label_file(kSample + "/label_2/000000.txt")) {
      if (o.type != "Car") continue;
      o.x += 0.3, o.z -= 0.4;
      f.proposals.push_back(o);
    }
    snvc::Box behind = f.proposals.at(0);
    behind.z = -5;
    f.proposals.push_back(behind);
    return f;
  }();
  return f;
}

// The message of the snvc::Error a call throws, "" if none (tests/common/error_of.hpp).
std::string message_of(const std::function<void()>& f) { return test::error_of(f); }

// A copy of `bgr` in the caller's own layout: `order`, rows padded to `stride` bytes.
std::vector<uint8_t> own_layout(const cv::Mat& bgr, snvc::ImageView::Order order, size_t stride) {
  cv::Mat m;  // not `m = bgr`: cvtColor would then convert the caller's image in place
  if (order == snvc::ImageView::Order::kRGB)
    cv::cvtColor(bgr, m, cv::COLOR_BGR2RGB);
  else
    m = bgr;
  std::vector<uint8_t> out(stride * m.rows, 0xAB);
  for (int y = 0; y < m.rows; ++y) std::memcpy(out.data() + y * stride, m.ptr(y), 3 * m.cols);
  return out;
}

void expect_same(const std::vector<snvc::RefinedBox>& a, const std::vector<snvc::RefinedBox>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(a[i].status, b[i].status);
    EXPECT_EQ(snvc::kitti::format_label_line(a[i].box), snvc::kitti::format_label_line(b[i].box));
    EXPECT_EQ(a[i].box.x, b[i].box.x);  // the same process and CPU: the same bits
    EXPECT_EQ(a[i].box.z, b[i].box.z);
    EXPECT_EQ(a[i].box.ry, b[i].box.ry);
  }
}

std::vector<snvc::RefinedBox> refined_with_mat() {
  static const auto r = [] {
    snvc::Refiner refiner(kVa, {.batch = 2});
    return refiner.refine(frame().left, frame().right, frame().calib, frame().proposals);
  }();
  return r;
}

}  // namespace

TEST(ApiRefiner, RefinesLikeSnvcRefineAndSaysWhatItCannotSee) {
  const Frame& f = frame();
  const auto r = refined_with_mat();
  ASSERT_EQ(r.size(), f.proposals.size());
  size_t refined = 0;
  for (size_t i = 0; i + 1 < r.size(); ++i) {
    refined += r[i].status == snvc::RefinedBox::Status::kRefined;
    EXPECT_EQ(r[i].part_confidence.size(), 9u);
    EXPECT_EQ(r[i].box.box2d, f.proposals[i].box2d);  // only x, z, ry, alpha change
    EXPECT_EQ(r[i].box.h, f.proposals[i].h);
  }
  EXPECT_GT(refined, 0u);
  EXPECT_EQ(r.back().status, snvc::RefinedBox::Status::kNotSeen);
  EXPECT_NE(r.back().why.find("behind"), std::string::npos) << r.back().why;
  EXPECT_EQ(r.back().box.z, -5);

  // snvc refine on the same proposals (its output holds 6 decimals).
  const fs::path d = fresh_dir("refine");
  fs::create_directories(d / "proposals");
  {
    std::ofstream p(d / "proposals" / "000000.txt");
    for (auto b : f.proposals) {
      b.score = 0.9;
      p << snvc::kitti::format_label_line(b) << "\n";
    }
  }
  // format_label_line rounds to 2 decimals: refine those rounded proposals here too.
  const auto rounded = snvc::kitti::read_label_file((d / "proposals" / "000000.txt").string());
  snvc::Refiner refiner(kVa, {.batch = 3});
  const auto mine = refiner.refine(f.left, f.right, f.calib, rounded);
  ASSERT_EQ(run_snvc("refine --data '" + kSample + "' --proposals '" + (d / "proposals").string() + "' --out '" +
                         (d / "out").string() + "' --weights '" + kVa + "'",
                     d / "log.txt"),
            0);
  const auto cli = snvc::kitti::read_label_file((d / "out" / "000000.txt").string());
  ASSERT_EQ(cli.size(), mine.size());
  for (size_t i = 0; i < cli.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_NEAR(cli[i].x, mine[i].box.x, 5e-7);
    EXPECT_NEAR(cli[i].z, mine[i].box.z, 5e-7);
    EXPECT_NEAR(cli[i].ry, mine[i].box.ry, 5e-7);
    EXPECT_NEAR(cli[i].alpha, mine[i].box.alpha, 5e-7);
  }
  fs::remove_all(d);
}

TEST(ApiRefiner, ImageViewsOfEitherOrderAndAnyStrideGiveTheSameBoxes) {
  const Frame& f = frame();
  snvc::Refiner refiner(kVa, {.batch = 2});
  for (const auto order : {snvc::ImageView::Order::kRGB, snvc::ImageView::Order::kBGR}) {
    SCOPED_TRACE(order == snvc::ImageView::Order::kRGB ? "rgb" : "bgr");
    const size_t stride = 3 * f.left.cols + 13;
    const auto l = own_layout(f.left, order, stride), r = own_layout(f.right, order, stride);
    const snvc::ImageView lv{l.data(), f.left.cols, f.left.rows, stride, order};
    const snvc::ImageView rv{r.data(), f.right.cols, f.right.rows, stride, order};
    expect_same(refiner.refine(lv, rv, f.calib, f.proposals), refined_with_mat());
  }
}

TEST(ApiRefiner, ErrorsNameTheirCause) {
  const Frame& f = frame();
  EXPECT_NE(message_of([] { snvc::Refiner r(kM); }).find("holds the main-scale network M, not a Vernier network"), std::string::npos);
  EXPECT_NE(message_of([] { snvc::Refiner r(kVs); }).find("V-S weights sample M's geometric volume: give M's weights"),
            std::string::npos);
  EXPECT_NE(message_of([] { snvc::Refiner r(kVa, {.main_weights = kM}); }).find("main_weights is for V-S weights"),
            std::string::npos);
  EXPECT_NE(message_of([] { snvc::Refiner r(kVs, {.main_weights = kVa}); }).find("holds V-A, not the main-scale network M"),
            std::string::npos);
  EXPECT_NE(message_of([] { snvc::Refiner r("/nonexistent/va.safetensors"); }).find("/nonexistent/va.safetensors"),
            std::string::npos);
  snvc::Refiner refiner(kVa, {.batch = 1});
  auto bad = f.proposals;
  bad.at(1).w = 0;
  EXPECT_NE(message_of([&] { refiner.refine(f.left, f.right, f.calib, bad); }).find("box 1: h, w and l must be positive"),
            std::string::npos);
  bad.at(1).w = 1.6, bad.at(1).ry = std::nan("");
  EXPECT_NE(message_of([&] { refiner.refine(f.left, f.right, f.calib, bad); }).find("box 1:"), std::string::npos);
  const cv::Mat small = f.right(cv::Rect(0, 0, 100, 100));
  EXPECT_NE(message_of([&] { refiner.refine(f.left, small, f.calib, f.proposals); }).find("differ in size"),
            std::string::npos);
  cv::Mat grey;
  cv::cvtColor(f.left, grey, cv::COLOR_BGR2GRAY);
  EXPECT_NE(message_of([&] { refiner.refine(grey, grey, f.calib, f.proposals); }).find("8-bit 3-channel"),
            std::string::npos);
  const snvc::ImageView null_view{nullptr, 10, 10, 30};
  EXPECT_NE(message_of([&] { refiner.refine(null_view, null_view, f.calib, f.proposals); }).find("left image: no pixel"),
            std::string::npos);
  std::vector<uint8_t> px(100 * 100 * 3);
  const snvc::ImageView narrow{px.data(), 100, 100, 299};
  EXPECT_NE(message_of([&] { refiner.refine(narrow, narrow, f.calib, f.proposals); }).find("row stride 299"),
            std::string::npos);
  // The refiner still works after the errors.
  expect_same(refiner.refine(f.left, f.right, f.calib, f.proposals), refined_with_mat());
}

TEST(ApiRefiner, SeparateRefinersRunConcurrently) {
  const Frame& f = frame();
  std::vector<snvc::RefinedBox> out[2];
  std::string err[2];
  std::thread t[2];
  for (int k = 0; k < 2; ++k)
    t[k] = std::thread([&, k] {
      try {
        snvc::Refiner refiner(kVa, {.batch = 2});
        for (int rep = 0; rep < 2; ++rep) out[k] = refiner.refine(f.left, f.right, f.calib, f.proposals);
      } catch (const std::exception& e) {
        err[k] = e.what();
      }
    });
  for (auto& th : t) th.join();
  for (int k = 0; k < 2; ++k) {
    SCOPED_TRACE(k);
    EXPECT_EQ(err[k], "");
    expect_same(out[k], refined_with_mat());
  }
}

// V-S through the Refiner: M's volume of the frame, then V-S on the given boxes; the same boxes as the cascade
// M -> V-S gives for M's own detections (the Detector with V-S and budget "all").
TEST(ApiRefiner, V_SRefinesGivenBoxesFromM_sVolume) {
  const Frame& f = frame();
  snvc::DetectorOptions o;
  o.max_boxes = 3;
  snvc::Detector m_only(kM, o);
  const auto m_boxes = m_only.detect(f.left, f.right, f.calib);
  ASSERT_FALSE(m_boxes.empty());
  o.refine_weights = kVs;
  snvc::Detector cascade(kM, o);
  const auto cascaded = cascade.detect(f.left, f.right, f.calib);
  snvc::Refiner vs(kVs, {.batch = 4, .main_weights = kM});
  const auto refined = vs.refine(f.left, f.right, f.calib, m_boxes);
  ASSERT_EQ(refined.size(), m_boxes.size());
  ASSERT_EQ(cascaded.size(), m_boxes.size());
  size_t seen = 0;
  for (size_t i = 0; i < refined.size(); ++i) {
    SCOPED_TRACE(i);
    seen += refined[i].status != snvc::RefinedBox::Status::kNotSeen;
    // The cascade re-sorts by score (unchanged without a policy): the same order.
    EXPECT_EQ(snvc::kitti::format_label_line(refined[i].box), snvc::kitti::format_label_line(cascaded[i]));
  }
  EXPECT_GT(seen, 0u);
}

TEST(ApiDetector, DetectsLikeSnvcDetectWithTheCascade) {
  const Frame& f = frame();
  const fs::path d = fresh_dir("detect");
  std::ofstream(d / "split.txt") << "000000\n";
  ASSERT_EQ(run_snvc("detect --data '" + kSample + "' --split '" + (d / "split.txt").string() + "' --out '" +
                         (d / "out").string() + "' --weights '" + kM + "' --refine va --refine-weights '" + kVa +
                         "' --refine-budget top:3",
                     d / "log.txt"),
            0);
  std::ifstream in(d / "out" / "000000.txt");
  std::stringstream cli;
  cli << in.rdbuf();

  snvc::DetectorOptions o;
  o.refine_weights = kVa;
  o.refine_budget = "top:3";
  o.depth_map = true;
  snvc::Detector det(kM, o);
  std::string mine;
  for (const auto& b : det.detect(f.left, f.right, f.calib)) mine += snvc::kitti::format_label_line(b) + "\n";
  EXPECT_EQ(mine, cli.str());
  EXPECT_EQ(det.stats().frames, 1u);
  EXPECT_EQ(det.stats().refined + det.stats().filtered + det.stats().not_seen, std::min<size_t>(3, det.stats().boxes));
  EXPECT_EQ(det.last_depth_map().type(), CV_16U);
  EXPECT_EQ(det.last_depth_map().size(), f.left.size());

  EXPECT_NE(message_of([] { snvc::Detector x(kVa); }).find("holds V-A, not the main-scale network M"),
            std::string::npos);
  snvc::DetectorOptions wrong;
  wrong.refine_weights = kM;
  EXPECT_NE(message_of([&] { snvc::Detector x(kM, wrong); }).find("not a Vernier network"), std::string::npos);
  wrong.refine_weights = kVa, wrong.refine_budget = "top:zero";
  EXPECT_NE(message_of([&] { snvc::Detector x(kM, wrong); }).find("top:zero"), std::string::npos);
  fs::remove_all(d);
}

TEST(ApiEvaluate, ReturnsSnvcEvalsJson) {
  // Detections: the ground truth of the sample, every box moved 0.5 m deeper, with scores.
  const fs::path d = fresh_dir("eval");
  fs::create_directories(d / "det");
  for (const auto& e : fs::directory_iterator(kSample + "/label_2")) {
    std::ofstream out(d / "det" / e.path().filename());
    double score = 0.99;
    for (auto o : snvc::kitti::read_label_file(e.path().string())) {
      if (o.type == "DontCare") continue;
      o.z += 0.5, o.score = score, score -= 0.01;
      out << snvc::kitti::format_label_line(o) << "\n";
    }
  }
  const std::string gt = kSample + "/label_2", det = (d / "det").string();
  ASSERT_EQ(run_snvc("eval --gt '" + gt + "' --det '" + det + "' --json '" + (d / "e.json").string() + "'",
                     d / "log.txt"),
            0);
  std::ifstream in(d / "e.json");
  std::stringstream cli;
  cli << in.rdbuf();
  EXPECT_EQ(snvc::evaluate_json(gt, det), cli.str());
  EXPECT_NE(message_of([&] { snvc::evaluate_json(gt, det, "", {"Boat"}); }).find("Boat"), std::string::npos);
  fs::remove_all(d);
}
