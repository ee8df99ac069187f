// snvc-synth: the synthetic KITTI generator. Labels against the renderer's own pixels, LiDAR against both
// rendered views, determinism, the files against our KITTI readers, the CLI's errors, and the bundled sample.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <sstream>

#include "common.hpp"
#include "generator.hpp"
#include "lidar.hpp"
#include "render.hpp"
#include "scene.hpp"
#include "snvc/error.hpp"
#include "snvc/kitti/calib.hpp"
#include "snvc/kitti/label.hpp"

namespace fs = std::filesystem;
using namespace snvc::synth;
using snvc::kitti::Object;
using namespace synth_test;

namespace {

constexpr double kPi = 3.14159265358979323846;
const fs::path kSample = fs::path(SNVC_SOURCE_DIR) / "tests" / "data" / "sample";
constexpr uint64_t kSampleSeed = 2026;  // tests/data/sample/README.md

std::vector<std::string> read_ids(const fs::path& p) {
  std::vector<std::string> ids;
  std::ifstream f(p);
  for (std::string s; std::getline(f, s);)
    if (!s.empty()) ids.push_back(s);
  return ids;
}

std::vector<float> read_velo(const fs::path& p) {
  const std::string b = slurp(p);
  std::vector<float> v(b.size() / 4);
  std::memcpy(v.data(), b.data(), v.size() * 4);
  return v;
}

// Frames used by the in-process tests (rendered once, shared).
const std::vector<Frame>& frames() {
  static const std::vector<Frame> f = [] {
    std::vector<Frame> v;
    for (int i = 0; i < 6; ++i) v.push_back(generate_frame(11, i));
    return v;
  }();
  return f;
}

}  // namespace

// ---------------------------------------------------------------- labels against the 3D boxes and the pixels

TEST(SynthLabels, BoxesProjectOntoTheir2DBoxesInTheBundledSample) {
  const fs::path tr = kSample / "training";
  ASSERT_TRUE(fs::exists(tr)) << tr;
  int checked = 0, untruncated = 0;
  for (const auto& id : read_ids(kSample / "ImageSets" / "trainval.txt")) {
    const auto calib = snvc::kitti::read_calib_file((tr / "calib" / (id + ".txt")).string());
    const cv::Mat img = cv::imread((tr / "image_2" / (id + ".png")).string());
    for (const Object& o : snvc::kitti::read_label_file((tr / "label_2" / (id + ".txt")).string())) {
      if (o.type != "Car") continue;
      std::array<double, 4> b{};
      ASSERT_TRUE(
          project_box(calib.P[2], box_corners(o.h, o.w, o.l, o.x, o.y, o.z, o.ry), img.cols, img.rows, b));
      for (int k = 0; k < 4; ++k)
        EXPECT_NEAR(b[static_cast<size_t>(k)], o.box2d[static_cast<size_t>(k)], 1.0)
            << id << " " << snvc::kitti::format_label_line(o);
      ++checked;
      untruncated += o.truncated == 0;
    }
  }
  EXPECT_GE(checked, 20);
  EXPECT_GE(untruncated, 10);
}

TEST(SynthLabels, RenderedCarFillsItsBoxAndStaysInside) {
  int checked = 0;
  for (const Frame& f : frames()) {
    const int ss = f.left.object.cols / f.scene.width;
    for (const CarVisibility& v : f.vis) {
      if (!v.labelled || v.dont_care || v.truncation > 0 || v.visible_fraction < 0.999) continue;
      const int obj = f.scene.cars[static_cast<size_t>(v.car)].obj;
      double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
      for (int y = 0; y < f.left.object.rows; ++y)
        for (int x = 0; x < f.left.object.cols; ++x)
          if (f.left.object.at<int32_t>(y, x) == obj) {
            const double u = (x + 0.5) / ss - 0.5, w = (y + 0.5) / ss - 0.5;
            x0 = std::min(x0, u), x1 = std::max(x1, u), y0 = std::min(y0, w), y1 = std::max(y1, w);
          }
      const auto& b = v.box;
      EXPECT_GE(x0, b[0] - 1.0);
      EXPECT_GE(y0, b[1] - 1.0);
      EXPECT_LE(x1, b[2] + 1.0);
      EXPECT_LE(y1, b[3] + 1.0);
      // The mesh fills the box: the silhouette spans most of its width and height.
      EXPECT_GE(x1 - x0 + 1, 0.8 * (b[2] - b[0])) << "car " << v.car;
      EXPECT_GE(y1 - y0 + 1, 0.8 * (b[3] - b[1])) << "car " << v.car;
      ++checked;
    }
  }
  EXPECT_GE(checked, 5);
}

// Occlusion and truncation recounted independently: visible samples of the antialiased render against the car
// rasterized alone (z-buffer rasterizer, supersampled), truncation from the car alone on a canvas 3x the
// image.
TEST(SynthLabels, OcclusionAndTruncationAgreeWithAVisibilityCount) {
  int occluded = 0, truncated = 0, labelled = 0, dontcare = 0;
  for (const Frame& f : frames()) {
    const Scene& s = f.scene;
    const int W = s.width, H = s.height, ss = f.left.object.cols / W;
    const Camera cam_ss = make_camera(s.calib.P[2], W, H, ss);
    const Camera cam_x = make_camera(s.calib.P[2], W, H, 1, W, H);
    std::vector<const Object*> cars;
    for (const Object& o : f.labels)
      if (o.type == "Car") cars.push_back(&o);
    size_t next_car = 0;
    std::vector<std::pair<double, const CarVisibility*>> order;
    for (const CarVisibility& v : f.vis)
      if (v.labelled && !v.dont_care) order.emplace_back(s.cars[static_cast<size_t>(v.car)].z, &v);
    std::stable_sort(order.begin(), order.end(), [](auto& a, auto& b) { return a.first < b.first; });
    ASSERT_EQ(order.size(), cars.size());
    for (auto& [z, vp] : order) {
      const CarVisibility& v = *vp;
      const Car& car = s.cars[static_cast<size_t>(v.car)];
      const Obj& ob = s.objs[static_cast<size_t>(car.obj)];
      const Object& lab = *cars[next_car++];
      ASSERT_DOUBLE_EQ(lab.z, car.z);
      VisBuffer alone, ext;
      rasterize(s.tris, cam_ss, alone, ob.tri_begin, ob.tri_end);
      long n_alone = 0, n_vis = 0;
      for (size_t k = 0; k < alone.tri.size(); ++k) {
        if (alone.tri[k] < 0) continue;
        ++n_alone;
        n_vis += f.left.object.at<int32_t>(static_cast<int>(k / alone.width),
                                           static_cast<int>(k % alone.width)) == car.obj;
      }
      rasterize(s.tris, cam_x, ext, ob.tri_begin, ob.tri_end);
      long n_tot = 0, n_in = 0;
      for (size_t k = 0; k < ext.tri.size(); ++k) {
        if (ext.tri[k] < 0) continue;
        const int x = static_cast<int>(k % ext.width), y = static_cast<int>(k / ext.width);
        ++n_tot;
        n_in += x >= W && x < 2 * W && y >= H && y < 2 * H;
      }
      ASSERT_GT(n_alone, 0);
      const double trunc = 1.0 - static_cast<double>(n_in) / n_tot,
                   vis = static_cast<double>(n_vis) / n_alone;
      EXPECT_NEAR(lab.truncated, trunc, 0.011) << snvc::kitti::format_label_line(lab);
      const double thresholds[3] = {0.95, 0.6, 0.2};
      bool near_threshold = false;
      for (double t : thresholds) near_threshold = near_threshold || std::fabs(vis - t) < 0.03;
      // KITTI's levels from the visible fraction, stated here independently of the generator's code.
      const int expected = vis >= 0.95 ? 0 : vis >= 0.6 ? 1 : vis >= 0.2 ? 2 : 3;
      if (!near_threshold) {
        EXPECT_EQ(lab.occluded, expected) << "visible " << vis << ": " << snvc::kitti::format_label_line(lab);
      }
      EXPECT_GE(vis, kMinVisibleFraction - 0.03);
      occluded += lab.occluded > 0;
      truncated += lab.truncated > 0;
      ++labelled;
    }
    for (const Object& o : f.labels) dontcare += o.type == "DontCare";
  }
  // The frames must exercise the code: occluded and truncated cars, and DontCare regions.
  EXPECT_GE(labelled, 15);
  EXPECT_GE(occluded, 3);
  EXPECT_GE(truncated, 3);
  EXPECT_GE(dontcare, 1);
}

// ---------------------------------------------------------------- LiDAR and stereo

TEST(SynthLidar, PointsLandOnTheRenderedSurfaceInBothViews) {
  long both = 0, agree = 0, agree_r = 0, same_depth = 0, hidden = 0;
  std::vector<double> errs;
  for (const Frame& f : frames()) {
    const auto& c = f.scene.calib;
    const double fb = c.P[2](0, 0) * c.baseline();
    const Eigen::Matrix3d R = c.R0_rect * c.Tr_velo_to_cam.leftCols<3>();
    const Eigen::Vector3d t = c.R0_rect * c.Tr_velo_to_cam.col(3);
    ASSERT_EQ(f.velo.size() % 4, 0u);
    for (size_t i = 0; i < f.velo.size(); i += 4) {
      const Eigen::Vector3d X = R * Eigen::Vector3d(f.velo[i], f.velo[i + 1], f.velo[i + 2]) + t;
      if (X.z() < 2) continue;
      const Eigen::Vector3d l = c.P[2].leftCols<3>() * X + c.P[2].col(3),
                            r = c.P[3].leftCols<3>() * X + c.P[3].col(3);
      const double ul = l.x() / l.z(), vl = l.y() / l.z(), ur = r.x() / r.z(), vr = r.y() / r.z();
      // Inverse depth is affine in the image on a plane: interpolate it bilinearly (all 4 pixels valid).
      auto inv_depth = [](const cv::Mat& d, double u, double v) {
        const int x0 = static_cast<int>(std::floor(u)), y0 = static_cast<int>(std::floor(v));
        if (x0 < 0 || y0 < 0 || x0 + 1 >= d.cols || y0 + 1 >= d.rows) return -1.0;
        const double a = u - x0, b = v - y0;
        double s = 0;
        for (int j = 0; j < 2; ++j)
          for (int i = 0; i < 2; ++i) {
            const float z = d.at<float>(y0 + j, x0 + i);
            if (z <= 0) return -1.0;  // sky or an object boundary inside the pixel
            s += (i ? a : 1 - a) * (j ? b : 1 - b) / z;
          }
        return s;
      };
      const double il = inv_depth(f.left.depth, ul, vl), ir = inv_depth(f.right.depth, ur, vr);
      if (il <= 0 || ir <= 0) continue;
      const double zl = 1 / il, zr = 1 / ir;
      // Hidden in a view by something nearer (the LiDAR sits 27 cm behind the cameras, the right camera 54 cm
      // to the right of the left one): not a disagreement. A point in front of the rendered surface is one.
      const double gap = std::max(0.3, 0.03 * X.z());
      if (zl < X.z() - gap || zr < X.z() - gap) {
        ++hidden;
        continue;
      }
      ++both;
      const double disp = ul - ur;  // the point's disparity
      agree += std::fabs(disp - fb / zl) < 0.5;
      agree_r += std::fabs(disp - fb / zr) < 0.5;
      // The same surface: the point's depth is the rendered depth (0.2 %).
      same_depth += std::fabs(X.z() - zl) < 0.002 * zl && std::fabs(X.z() - zr) < 0.002 * zr;
      errs.push_back(std::fabs(disp - fb / zl));
    }
  }
  ASSERT_GE(both, 20000);
  std::nth_element(errs.begin(), errs.begin() + static_cast<long>(errs.size() / 2), errs.end());
  EXPECT_LT(errs[errs.size() / 2], 0.05) << "median disparity error (px)";
  EXPECT_GE(static_cast<double>(same_depth) / both, 0.98) << same_depth << " / " << both;
  EXPECT_LT(static_cast<double>(hidden) / (both + hidden), 0.15) << hidden << " hidden of " << both + hidden;
  EXPECT_GE(static_cast<double>(agree) / both, 0.995) << agree << " / " << both;
  EXPECT_GE(static_cast<double>(agree_r) / both, 0.995) << agree_r << " / " << both;
}

TEST(SynthLidar, SixtyFourBeamPatternAndCarPoints) {
  const auto el = hdl64_elevations();
  ASSERT_EQ(el.size(), 64u);
  EXPECT_DOUBLE_EQ(el.front(), 2.0);
  EXPECT_NEAR(el.back(), -24.33, 1e-9);
  // Points hit cars: some points fall inside a labelled car's 3D box (foreground occupancy labels need them).
  const Frame& f = frames()[0];
  const auto& c = f.scene.calib;
  const Eigen::Matrix3d R = c.R0_rect * c.Tr_velo_to_cam.leftCols<3>();
  const Eigen::Vector3d t = c.R0_rect * c.Tr_velo_to_cam.col(3);
  long in_cars = 0;
  std::set<int> rings;
  for (size_t i = 0; i < f.velo.size(); i += 4) {
    const Eigen::Vector3d pv(f.velo[i], f.velo[i + 1], f.velo[i + 2]);
    rings.insert(
        static_cast<int>(std::lround(std::atan2(pv.z(), std::hypot(pv.x(), pv.y())) * 180 / kPi * 6)));
    EXPECT_GE(f.velo[i + 3], 0.f);
    EXPECT_LE(f.velo[i + 3], 1.f);
    const Eigen::Vector3d X = R * pv + t;
    for (const Car& car : f.scene.cars) {
      const double dx = X.x() - car.x, dz = X.z() - car.z, cr = std::cos(car.ry), sr = std::sin(car.ry);
      const double lx = cr * dx - sr * dz, lz = sr * dx + cr * dz;
      if (std::fabs(lx) <= car.l / 2 + 0.01 && std::fabs(lz) <= car.w / 2 + 0.01 && X.y() <= car.y + 0.01 &&
          X.y() >= car.y - car.h - 0.01)
        ++in_cars;
    }
  }
  EXPECT_GE(in_cars, 100);
  EXPECT_GE(rings.size(), 50u);
}

TEST(SynthRender, LeftAndRightDepthMapsAgreeThroughDisparity) {
  const Frame& f = frames()[1];
  const auto& c = f.scene.calib;
  const double fb = c.P[2](0, 0) * c.baseline();
  long n = 0, ok = 0;
  for (int y = 0; y < f.left.depth.rows; y += 2)
    for (int x = 0; x < f.left.depth.cols; x += 2) {
      const float z = f.left.depth.at<float>(y, x);
      if (z <= 0) continue;
      const int xr = static_cast<int>(std::lround(x - fb / z));
      if (xr < 0) continue;
      const float zr = f.right.depth.at<float>(y, xr);
      if (zr <= 0) continue;
      if (zr < z - std::max(0.3, 0.03 * z)) continue;  // hidden from the right camera by something nearer
      ++n;
      ok += std::fabs(fb / z - fb / zr) < 0.5;
    }
  ASSERT_GE(n, 40000);
  EXPECT_GE(static_cast<double>(ok) / n, 0.995) << ok << " / " << n;
}

// ---------------------------------------------------------------- scene statistics and geometry

TEST(SynthScene, CarSizesHeadingsCountsAndNoIntersections) {
  std::vector<double> h, w, l;
  int along = 0, oncoming = 0, crossing = 0, max_n = 0, zero_frames = 0;
  for (int i = 0; i < 300; ++i) {
    const Scene s = sample_scene(5, i);
    max_n = std::max(max_n, static_cast<int>(s.cars.size()));
    zero_frames += s.cars.empty();
    EXPECT_LE(s.cars.size(), 15u);
    EXPECT_FALSE(s.distractors.empty());
    for (size_t a = 0; a < s.cars.size(); ++a) {
      const Car& c = s.cars[a];
      h.push_back(c.h), w.push_back(c.w), l.push_back(c.l);
      EXPECT_GE(c.z, 3.0);
      EXPECT_LE(c.z, 70.0);
      EXPECT_LE(std::fabs(c.ry), kPi + 1e-9);
      EXPECT_DOUBLE_EQ(c.y, s.ground_y);
      const double rel = std::remainder(c.ry - (s.road.yaw - kPi / 2), 2 * kPi);
      if (std::fabs(rel) < 0.3)
        ++along;
      else if (std::fabs(rel) > kPi - 0.3)
        ++oncoming;
      else if (std::fabs(std::fabs(rel) - kPi / 2) < 0.3)
        ++crossing;
      for (size_t b = a + 1; b < s.cars.size(); ++b)
        EXPECT_FALSE(bev_overlap(c, s.cars[b])) << "frame " << i << " cars " << a << "," << b;
      // The car's mesh lies inside its label box.
      const Obj& o = s.objs[static_cast<size_t>(c.obj)];
      for (int t = o.tri_begin; t < o.tri_end; ++t)
        for (const auto& p : s.tris[static_cast<size_t>(t)].p) {
          const double dx = p.x() - c.x, dz = p.z() - c.z, cr = std::cos(c.ry), sr = std::sin(c.ry);
          ASSERT_LE(std::fabs(cr * dx - sr * dz), c.l / 2 + 1e-4);
          ASSERT_LE(std::fabs(sr * dx + cr * dz), c.w / 2 + 1e-4);
          ASSERT_LE(p.y(), c.y + 1e-4);
          ASSERT_GE(p.y(), c.y - c.h - 1e-4);
        }
    }
  }
  auto mean_sd = [](const std::vector<double>& v, double& m, double& sd) {
    m = 0;
    for (double x : v) m += x;
    m /= static_cast<double>(v.size());
    sd = 0;
    for (double x : v) sd += (x - m) * (x - m);
    sd = std::sqrt(sd / static_cast<double>(v.size()));
  };
  ASSERT_GE(h.size(), 1000u);
  double m, sd;
  mean_sd(h, m, sd);
  EXPECT_NEAR(m, 1.53, 0.02);
  EXPECT_NEAR(sd, 0.14, 0.02);
  mean_sd(w, m, sd);
  EXPECT_NEAR(m, 1.63, 0.02);
  EXPECT_NEAR(sd, 0.10, 0.02);
  mean_sd(l, m, sd);
  EXPECT_NEAR(m, 3.88, 0.03);
  EXPECT_NEAR(sd, 0.43, 0.04);
  EXPECT_GT(along, 100);
  EXPECT_GT(oncoming, 50);
  EXPECT_GT(crossing, 10);
  EXPECT_GE(max_n, 13);
  EXPECT_GE(zero_frames, 1);
}

// ---------------------------------------------------------------- determinism, files, CLI

TEST(SynthDeterminism, SameSeedSameFrameDifferentSeedDifferentFrame) {
  FrameOptions o;
  o.supersample = 1;
  const Frame a = generate_frame(99, 4, o), b = generate_frame(99, 4, o), c = generate_frame(100, 4, o);
  EXPECT_EQ(cv::norm(a.left.image, b.left.image, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a.right.image, b.right.image, cv::NORM_INF), 0.0);
  EXPECT_EQ(a.velo, b.velo);
  ASSERT_EQ(a.labels.size(), b.labels.size());
  for (size_t i = 0; i < a.labels.size(); ++i)
    EXPECT_EQ(snvc::kitti::format_label_line(a.labels[i]), snvc::kitti::format_label_line(b.labels[i]));
  EXPECT_GT(cv::norm(a.left.image, c.left.image, cv::NORM_L1), 0.0);
}

TEST(SynthCli, DatasetLayoutParsesAndFramesDoNotDependOnCountOrJobs) {
  const fs::path A = temp_dir("a"), B = temp_dir("b");
  const std::string exe = SNVC_SYNTH_EXE;
  ASSERT_EQ(run(exe + " --out " + A.string() + " --frames 2 --seed 3 --aa 1 --quiet"), 0);
  ASSERT_EQ(
      run(exe + " --out " + B.string() + " --frames 3 --seed 3 --aa 1 --jobs 2 --split-val 0.34 --quiet"), 0);
  for (const char* sub : {"image_2/000001.png", "image_3/000001.png", "label_2/000001.txt",
                          "calib/000001.txt", "velodyne/000001.bin"}) {
    const std::string a = slurp(A / "training" / sub), b = slurp(B / "training" / sub);
    EXPECT_FALSE(a.empty()) << sub;
    EXPECT_EQ(a, b) << sub;
  }
  // Every file parses with our readers and has KITTI's shape.
  for (const auto& id : read_ids(B / "ImageSets" / "trainval.txt")) {
    const fs::path t = B / "training";
    const auto calib = snvc::kitti::read_calib_file((t / "calib" / (id + ".txt")).string());
    EXPECT_TRUE(calib.has_velo);
    EXPECT_NEAR(calib.P[2](0, 0), 721.5377, 1e-6);
    EXPECT_NEAR(calib.baseline(), 0.5327, 1e-3);
    for (const char* cam : {"image_2", "image_3"}) {
      const cv::Mat im = cv::imread((t / cam / (id + ".png")).string());
      EXPECT_EQ(im.cols, 1242);
      EXPECT_EQ(im.rows, 375);
    }
    EXPECT_EQ(fs::file_size(t / "velodyne" / (id + ".bin")) % 16, 0u);
    for (const Object& o : snvc::kitti::read_label_file((t / "label_2" / (id + ".txt")).string())) {
      EXPECT_TRUE(o.type == "Car" || o.type == "DontCare") << o.type;
      if (o.type != "Car") continue;
      EXPECT_GE(o.truncated, 0.0);
      EXPECT_LE(o.truncated, 1.0);
      EXPECT_GE(o.occluded, 0);
      EXPECT_LE(o.occluded, 3);
      EXPECT_LE(std::fabs(o.alpha), kPi + 0.01);
      EXPECT_NEAR(o.alpha, std::remainder(o.ry - std::atan2(o.x, o.z), 2 * kPi), 0.011);
    }
  }
  const auto tr = read_ids(B / "ImageSets" / "train.txt"), va = read_ids(B / "ImageSets" / "val.txt");
  EXPECT_EQ(tr.size(), 2u);
  EXPECT_EQ(va.size(), 1u);
  std::set<std::string> all(tr.begin(), tr.end());
  for (auto& v : va) EXPECT_TRUE(all.insert(v).second) << v << " in train and val";
  EXPECT_EQ(all, (std::set<std::string>{"000000", "000001", "000002"}));
  // An existing dataset is not overwritten without --force.
  int rc = 0;
  const std::string msg = run_output(exe + " --out " + A.string() + " --frames 1 --aa 1 --quiet", rc);
  EXPECT_EQ(rc, 1);
  EXPECT_NE(msg.find("--force"), std::string::npos) << msg;
  EXPECT_EQ(run(exe + " --out " + A.string() + " --frames 1 --aa 1 --quiet --force"), 0);
  // --depth writes the left view's depth map in KITTI's convention; without it there is no depth_2/.
  EXPECT_FALSE(fs::exists(A / "training" / "depth_2"));
  {
    const fs::path D = temp_dir("d");
    ASSERT_EQ(run(exe + " --out " + D.string() + " --frames 2 --seed 3 --aa 1 --depth --quiet"), 0);
    const cv::Mat png = cv::imread((D / "training" / "depth_2" / "000001.png").string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(png.type(), CV_16U);
    snvc::synth::FrameOptions fo;
    fo.supersample = 1;
    const Frame f = generate_frame(3, 1, fo);
    ASSERT_EQ(png.size(), f.left.depth.size());
    long valid = 0, wrong = 0;
    for (int y = 0; y < png.rows; ++y)
      for (int x = 0; x < png.cols; ++x) {
        const float z = f.left.depth.at<float>(y, x);
        const int v = png.at<uint16_t>(y, x);
        valid += v > 0;
        // Beyond 65535 / 256 = 256 m (the far ground) the encoding saturates.
        wrong += z > 0 ? std::abs(v - std::min(65535.0, z * 256.0)) > 0.5 : v != 0;
      }
    EXPECT_EQ(wrong, 0);
    EXPECT_GT(valid, png.total() / 3) << "most pixels show one surface";
    fs::remove_all(D);
  }
  // --no-lidar leaves velodyne/ out.
  const fs::path C = temp_dir("c");
  ASSERT_EQ(run(exe + " --out " + C.string() + " --frames 1 --aa 1 --no-lidar --quiet"), 0);
  EXPECT_TRUE(fs::exists(C / "training" / "image_2" / "000000.png"));
  EXPECT_FALSE(fs::exists(C / "training" / "velodyne"));
  fs::remove_all(C);
  // The picture command writes a PNG of the frame's size.
  const fs::path pic = A / "pic.png";
  ASSERT_EQ(run(exe + " draw --data " + (A / "training").string() + " --frame 1 --out " + pic.string() +
                " --lidar"),
            0);
  EXPECT_EQ(cv::imread(pic.string()).cols, 1242);
  fs::remove_all(A);
  fs::remove_all(B);
}

TEST(SynthCli, BadArgumentsFailClearly) {
  const std::string exe = SNVC_SYNTH_EXE;
  const fs::path d = temp_dir("bad");
  struct Case {
    std::string args, needle;
  } cases[] = {
      {"", "no arguments"},
      {"--frames 3", "--out"},
      {"--out " + d.string(), "--frames"},
      {"--out " + d.string() + " --frames 0", "--frames"},
      {"--out " + d.string() + " --frames x", "--frames"},
      {"--out " + d.string() + " --frames 2 --seed -1", "--seed"},
      {"--out " + d.string() + " --frames 2 --split-val 1.5", "--split-val"},
      {"--out " + d.string() + " --frames 2 --aa 9", "--aa"},
      {"--out " + d.string() + " --frames 2 --bogus", "--bogus"},
      {"--out " + d.string() + " --frames", "needs a value"},
      {"draw --data " + d.string(), "draw needs"},
  };
  for (const auto& c : cases) {
    int rc = 0;
    const std::string out = run_output(exe + " " + c.args, rc);
    EXPECT_EQ(rc, 2) << c.args << ": " << out;
    EXPECT_NE(out.find(c.needle), std::string::npos) << c.args << ": " << out;
  }
  EXPECT_FALSE(fs::exists(d));
  int rc = 0;
  const std::string help = run_output(exe + " --help", rc);
  EXPECT_EQ(rc, 0);
  for (const char* w :
       {"--out", "--frames", "--seed", "--split-val", "--jobs", "draw", "image_2", "velodyne"})
    EXPECT_NE(help.find(w), std::string::npos) << w;
  const std::string missing =
      run_output(exe + " draw --data " + d.string() + " --frame 0 --out " + (d / "x.png").string(), rc);
  EXPECT_EQ(rc, 1);
  EXPECT_NE(missing.find("cannot read"), std::string::npos) << missing;
}

TEST(SynthSplit, DisjointCompleteAndSeeded) {
  std::vector<int> tr, va, tr2, va2;
  split_ids(100, 1, 0.3, tr, va);
  EXPECT_EQ(va.size(), 30u);
  EXPECT_EQ(tr.size(), 70u);
  std::set<int> s(tr.begin(), tr.end());
  for (int v : va) EXPECT_TRUE(s.insert(v).second);
  EXPECT_EQ(s.size(), 100u);
  split_ids(100, 2, 0.3, tr2, va2);
  EXPECT_NE(va, va2);
  split_ids(10, 1, 0.0, tr, va);
  EXPECT_TRUE(va.empty());
  EXPECT_THROW(split_ids(10, 1, -0.1, tr, va), snvc::Error);
}

// ---------------------------------------------------------------- the bundled sample

TEST(SynthSample, IsWhatTheDocumentedCommandGenerates) {
  const auto ids = read_ids(kSample / "ImageSets" / "trainval.txt");
  ASSERT_GE(ids.size(), 8u);
  ASSERT_LE(ids.size(), 16u);
  // Frame 0 regenerated in-process must match the committed files (regenerate the sample with the command in
  // tests/data/sample/README.md after changing the generator).
  const Frame f = generate_frame(kSampleSeed, 0);
  const fs::path t = kSample / "training";
  const auto labels = snvc::kitti::read_label_file((t / "label_2" / "000000.txt").string());
  ASSERT_EQ(labels.size(), f.labels.size()) << "sample out of date";
  for (size_t i = 0; i < labels.size(); ++i)
    EXPECT_EQ(snvc::kitti::format_label_line(labels[i]), snvc::kitti::format_label_line(f.labels[i]))
        << "sample out of date";
  const cv::Mat img = cv::imread((t / "image_2" / "000000.png").string());
  ASSERT_FALSE(img.empty());
  EXPECT_LE(cv::norm(img, f.left.image, cv::NORM_L1) / static_cast<double>(img.total() * 3), 0.5)
      << "sample out of date";
  EXPECT_EQ(read_velo(t / "velodyne" / "000000.bin").size(), f.velo.size());
  // Sample statistics: cars, occlusion levels, DontCare regions, and KITTI's difficulty filters (min 2D
  // height 40 / 25 / 25 px, occlusion <= 0 / 1 / 2, truncation <= 0.15 / 0.3 / 0.5) select growing,
  // non-trivial subsets.
  int cars = 0, occl = 0, dc = 0, easy = 0, moderate = 0, hard = 0;
  for (const auto& id : ids)
    for (const Object& o : snvc::kitti::read_label_file((t / "label_2" / (id + ".txt")).string())) {
      dc += o.type == "DontCare";
      if (o.type != "Car") continue;
      ++cars;
      occl += o.occluded > 0;
      const double bh = o.box2d[3] - o.box2d[1];
      easy += bh >= 40 && o.occluded <= 0 && o.truncated <= 0.15;
      moderate += bh >= 25 && o.occluded <= 1 && o.truncated <= 0.3;
      hard += bh >= 25 && o.occluded <= 2 && o.truncated <= 0.5;
    }
  EXPECT_GE(cars, 30);
  EXPECT_GE(occl, 3);
  EXPECT_GE(dc, 1);
  EXPECT_GE(easy, 5);
  EXPECT_GT(moderate, easy);
  EXPECT_GT(hard, moderate);
  EXPECT_LT(hard, cars);
}

// The generator's calibration is KITTI's own (compared with a real KITTI file where the checkout has one).
TEST(SynthCalib, IsARealKittiCalibration) {
  const fs::path real = fs::path(SNVC_SOURCE_DIR) / ".." / "shared" / "data" / "kitti-real" / "training" /
                        "calib" / "000107.txt";
  if (!fs::exists(real))
    GTEST_SKIP() << "real KITTI frames not present (" << real << "): only on the development machines";
  const auto r = snvc::kitti::read_calib_file(real.string());
  const auto c = kitti_calibration();
  for (int i = 0; i < 4; ++i) EXPECT_LT((r.P[i] - c.P[i]).cwiseAbs().maxCoeff(), 1e-9) << "P" << i;
  EXPECT_LT((r.R0_rect - c.R0_rect).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((r.Tr_velo_to_cam - c.Tr_velo_to_cam).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((r.Tr_imu_to_velo - c.Tr_imu_to_velo).cwiseAbs().maxCoeff(), 1e-12);
}
