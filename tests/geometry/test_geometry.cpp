// Geometry and post-processing against the Python reference of the official pre/post-processing
// (tools/snvc_ref_geometry, fixtures written by tools/snvc_ref_geometry/make_fixtures.py), and the geometry
// on real KITTI frames (skipped when ../shared/data/kitti-real is absent).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "snvc/error.hpp"
#include "snvc/geometry/roi.hpp"
#include "snvc/kitti/calib.hpp"
#include "snvc/kitti/label.hpp"
#include "snvc/refine/postprocess.hpp"

using namespace snvc;
using nlohmann::json;

namespace {

std::string fixture(const std::string& name) {
  return std::string(SNVC_SOURCE_DIR) + "/tests/geometry/fixtures/" + name;
}

json load(const std::string& name) {
  std::ifstream in(fixture(name));
  EXPECT_TRUE(in.good()) << "missing " << fixture(name)
                         << " (generate with /usr/bin/python3 tools/snvc_ref_geometry/make_fixtures.py)";
  return json::parse(in);
}

geometry::Box3d box_of(const json& j) {
  geometry::Box3d b;
  b.h = j["h"], b.w = j["w"], b.l = j["l"], b.x = j["x"], b.y = j["y"], b.z = j["z"], b.ry = j["ry"];
  return b;
}

model::Config config_of(const json& j) {
  model::Config c;
  c.crop = j["crop"];
  for (int a = 0; a < 3; ++a) c.grid[a] = j["grid"][a], c.grid_range[a] = j["grid_range"][a];
  for (int a = 0; a < 2; ++a)
    c.x_range[a] = j["x_range"][a], c.y_range[a] = j["y_range"][a], c.z_range[a] = j["z_range"][a];
  return c;
}

geometry::Mat34 mat34(const json& j) {
  geometry::Mat34 P;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) P(r, c) = j[r][c];
  return P;
}

std::string kitti_real() { return std::string(SNVC_SOURCE_DIR) + "/../shared/data/kitti-real"; }

}  // namespace

TEST(Geometry, BoxPointsMatchReference) {
  const json d = load("geometry.json");
  for (const auto& c : d["box_points"]) {
    const auto pts = geometry::box_points(box_of(c["box"]));
    for (int p = 0; p < 9; ++p)
      for (int a = 0; a < 3; ++a) EXPECT_NEAR(pts[p][a], c["points"][p][a].get<double>(), 1e-8);
  }
}

TEST(Geometry, BasisIsRyPlusHalfPiAndGridPointsAreCPlusB) {
  // e_l is the KITTI heading (cos ry, 0, -sin ry); the box's front-centre is c + l/2 e_l.
  geometry::Box3d b{1.5, 1.7, 4.0, 2.0, 1.6, 20.0, 0.7};
  const auto B = geometry::roi_basis(b.ry);
  EXPECT_NEAR(B(0, 2), std::cos(0.7), 1e-12);
  EXPECT_NEAR(B(2, 2), -std::sin(0.7), 1e-12);
  EXPECT_NEAR((B.transpose() * B - Eigen::Matrix3d::Identity()).norm(), 0, 1e-12);
  const auto pts = geometry::box_points(b);
  const Eigen::Vector3d front = (pts[1] + pts[2] + pts[3] + pts[4]) / 4;
  EXPECT_NEAR((front - (geometry::roi_centre(b) + b.l / 2 * B.col(2))).norm(), 0, 1e-12);
  // Car's left side (points 1, 2: z_obj = +w/2) is at -w/2 along e_w.
  EXPECT_NEAR(((pts[1] + pts[2]) / 2 - (front - b.w / 2 * B.col(0))).norm(), 0, 1e-12);
}

TEST(Geometry, CropAffineAndGridCoordinatesMatchReference) {
  const json d = load("geometry.json");
  const geometry::Mat34 P[2] = {mat34(d["P2"]), mat34(d["P3"])};
  double worst_affine = 0, worst_grid = 0, worst_uv = 0;
  for (const auto& c : d["cases"]) {
    const auto cfg = config_of(d["configs"][c["config"].get<std::string>()]);
    const auto b = box_of(c["box"]);
    for (int v = 0; v < 2; ++v) {
      const json& ref = c["views"][v];
      const auto g = geometry::view_geometry(b, cfg, P[v]);
      ASSERT_EQ(geometry::check_view(g, 1242, 375) == geometry::ViewStatus::kBehindCamera, false);
      for (int p = 0; p < 9; ++p) {
        worst_uv = std::max(worst_uv, std::fabs(g.cuboid[p].uv.x() - ref["uv"][p][0].get<double>()));
        worst_uv = std::max(worst_uv, std::fabs(g.cuboid[p].uv.y() - ref["uv"][p][1].get<double>()));
      }
      for (int k = 0; k < 6; ++k)
        worst_affine = std::max(worst_affine, std::fabs(g.affine.m[k] - ref["affine"][k / 3][k % 3].get<double>()));
      std::vector<float> grid(2 * static_cast<size_t>(cfg.grid[0]) * cfg.grid[1] * cfg.grid[2]);
      geometry::grid_coordinates(b, cfg, P[v], g.affine, grid.data());
      ASSERT_EQ(grid.size(), 2 * ref["grid"].size());
      for (size_t p = 0; p < ref["grid"].size(); ++p)
        for (int k = 0; k < 2; ++k)
          worst_grid = std::max(worst_grid, std::fabs(grid[2 * p + k] - ref["grid"][p][k].get<double>()));
    }
  }
  std::printf("max |diff|: projected uv %.2e px, affine %.2e, grid coordinates %.2e\n", worst_uv,
              worst_affine, worst_grid);
  EXPECT_LE(worst_uv, 1e-5);
  // The official construction (float32 points through cv::getAffineTransform), bit for bit: warpAffine's 1/32 px
  // quantisation turns any difference into other crops.
  EXPECT_EQ(worst_affine, 0.0);
  EXPECT_LE(worst_grid, 1e-5);
}

TEST(Geometry, CropMatchesOpenCvReferenceAndNormalises) {
  const json d = load("crop.json");
  cv::Mat bgr = cv::imread(fixture(d["image"]), cv::IMREAD_COLOR);
  ASSERT_FALSE(bgr.empty());
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  model::Config cfg;
  for (int c = 0; c < 3; ++c) cfg.img_mean[c] = d["img_mean"][c], cfg.img_std[c] = d["img_std"][c];
  for (const auto& c : d["cases"]) {
    const int S = c["size"];
    // The affine from the case's points, built as the engine builds it, must be the official one exactly; then the
    // crop must be cv2.warpAffine's, pixel for pixel.
    std::vector<Eigen::Vector2d> uv;
    for (const auto& p : c["uv"]) uv.emplace_back(p[0].get<double>(), p[1].get<double>());
    const geometry::CropAffine M = geometry::crop_affine(uv, S, S);
    for (int k = 0; k < 6; ++k) EXPECT_EQ(M.m[k], c["affine"][k / 3][k % 3].get<double>()) << "affine entry " << k;
    const cv::Mat crop = geometry::crop_image(rgb, M, S);
    ASSERT_EQ(crop.rows, S);
    ASSERT_EQ(crop.type(), CV_8UC3);
    int worst = 0;
    for (int i = 0; i < S * S * 3; ++i)
      worst = std::max(worst, std::abs(crop.data[i] - c["crop"][i].get<int>()));
    EXPECT_EQ(worst, 0) << "crop differs from cv2.warpAffine";
    std::vector<float> norm(3 * S * S);
    geometry::normalise_crop(crop, cfg, norm.data());
    double worst_n = 0;
    for (size_t i = 0; i < norm.size(); ++i)
      worst_n = std::max(worst_n, std::fabs(norm[i] - c["normalised"][i].get<double>()));
    EXPECT_LE(worst_n, 1e-6);
  }
}

TEST(Geometry, BehindCameraAndOutsideImage) {
  model::Config cfg = model::Config::preset_named("tiny");
  geometry::Mat34 P;
  P << 720, 0, 610, 44, 0, 720, 175, 0.2, 0, 0, 1, 0.003;
  geometry::Box3d behind{1.5, 1.7, 4.0, 0.0, 1.6, 1.5, 0.3};  // the crop cuboid reaches behind the camera
  EXPECT_EQ(geometry::check_view(geometry::view_geometry(behind, cfg, P), 1242, 375),
            geometry::ViewStatus::kBehindCamera);
  geometry::Box3d far_left{1.5, 1.7, 4.0, -80.0, 1.6, 20, 0.3};
  EXPECT_EQ(geometry::check_view(geometry::view_geometry(far_left, cfg, P), 1242, 375),
            geometry::ViewStatus::kOutsideImage);
  geometry::Box3d ok{1.5, 1.7, 4.0, 3.0, 1.6, 20, 0.3};
  EXPECT_EQ(geometry::check_view(geometry::view_geometry(ok, cfg, P), 1242, 375), geometry::ViewStatus::kOk);
}

TEST(Postprocess, RefinedBoxesMatchReference) {
  const json d = load("postprocess.json");
  const auto cfg = config_of(d["config"]);
  double worst = 0;
  int kept = 0, rejected = 0;
  for (const auto& c : d["cases"]) {
    const auto b = box_of(c["box"]);
    const auto ncf = c["ncf"].get<std::vector<float>>();
    const auto coords = c["coords"].get<std::vector<float>>();
    ASSERT_EQ(ncf.size(), 9u * cfg.grid[1] * cfg.grid[2]);
    for (const char* mode : {"all", "center"}) {
      const json& ref = c[mode];
      const auto r = refine::refine_box(
          b, cfg, ncf.data(), coords.data(),
          std::string(mode) == "all" ? refine::PartsMode::kAll : refine::PartsMode::kCenter);
      ASSERT_EQ(r.kept, ref["kept"].get<bool>());
      for (int p = 0; p < 9; ++p) EXPECT_NEAR(r.conf[p], ref["conf"][p].get<double>(), 1e-7);
      worst = std::max(
          {worst, std::fabs(r.x - ref["x"].get<double>()), std::fabs(r.z - ref["z"].get<double>()),
           std::fabs(refine::wrap_pi(r.ry - ref["ry"].get<double>())),
           std::fabs(refine::wrap_pi(refine::alpha_of(r.x, r.z, r.ry) - ref["alpha"].get<double>()))});
      (r.kept ? kept : rejected)++;
      if (!r.kept) {
        EXPECT_TRUE(r.x == b.x && r.z == b.z && r.ry == b.ry);
      }
    }
  }
  std::printf("max |diff| x, z, ry, alpha vs the repo's SVD path: %.2e (%d kept, %d filtered)\n", worst, kept,
              rejected);
  EXPECT_GT(kept, 0);
  EXPECT_GT(rejected, 0);
  EXPECT_LE(worst, 1e-5);
}

TEST(Postprocess, RegistrationRecoversAKnownRigidMotion) {
  // Predicted parts = the proposal's parts rotated by delta about a shifted centre: the result must be that
  // box.
  model::Config cfg;
  cfg.grid = {4, 8, 12};
  geometry::Box3d b{1.5, 1.8, 4.2, 3.0, 1.7, 25.0, 2.9};
  geometry::Box3d t = b;
  t.x += 0.31, t.z -= 0.22, t.ry = refine::wrap_pi(b.ry + 0.4);
  const auto pts = geometry::box_points(t);
  std::vector<float> coords(18), ncf(9 * 8 * 12, 0.5f);
  const double s = std::sin(b.ry), c = std::cos(b.ry);
  for (int p = 0; p < 9; ++p) {
    const double dx = pts[p].x() - b.x, dz = pts[p].z() - b.z;
    const double xl = -s * dx - c * dz, zl = c * dx - s * dz;  // local (w, l) coordinates
    coords[2 * p] = static_cast<float>((xl - cfg.x_range[0]) / (cfg.x_range[1] - cfg.x_range[0]));
    coords[2 * p + 1] = static_cast<float>((zl - cfg.z_range[0]) / (cfg.z_range[1] - cfg.z_range[0]));
    ncf[p * 96 + 5] = 1.0f + 0.1f * p;  // unequal confidences
  }
  const auto r = refine::refine_box(b, cfg, ncf.data(), coords.data());
  ASSERT_TRUE(r.kept);
  EXPECT_NEAR(r.x, t.x, 2e-5);
  EXPECT_NEAR(r.z, t.z, 2e-5);
  EXPECT_NEAR(refine::wrap_pi(r.ry - t.ry), 0, 2e-6);
  const auto rc = refine::refine_box(b, cfg, ncf.data(), coords.data(), refine::PartsMode::kCenter);
  EXPECT_NEAR(rc.x, t.x, 2e-5);
  EXPECT_EQ(rc.ry, static_cast<float>(b.ry));
  ncf[17] = 2.01f;
  EXPECT_FALSE(refine::refine_box(b, cfg, ncf.data(), coords.data()).kept);
}

TEST(Postprocess, AlphaIsRyMinusViewingAngle) {
  EXPECT_NEAR(refine::alpha_of(0, 10, 0), 0, 1e-12);
  EXPECT_NEAR(refine::alpha_of(3, 20, 1.0), refine::wrap_pi(1.0 - std::atan2(3, 20)), 1e-12);
  EXPECT_NEAR(refine::alpha_of(-3, 20, 3.1), refine::wrap_pi(3.1 - std::atan2(-3, 20)), 1e-12);
  EXPECT_LE(std::fabs(refine::alpha_of(-30, 5, -3.1)), M_PI);
}

// Regression: wrap_pi(1e30) spun forever (a -= 2 pi makes no progress once |a| >~ 1e16), so did snvc refine on a
// proposal with rotation_y = 1e30.
TEST(Postprocess, WrapPiTakesConstantTimeForAnyFiniteAngle) {
  for (double a : {1e30, -1e30, 1e16, 1e11, -7.5e200, 1.7976931348623157e308}) {
    const double w = refine::wrap_pi(a);
    EXPECT_LE(std::fabs(w), M_PI) << a;
    EXPECT_EQ(w, std::remainder(a, 2 * M_PI)) << a;  // the exact reduction
  }
  // inside 8 pi the reference's loop, bit for bit
  EXPECT_EQ(refine::wrap_pi(3.5), 3.5 - 2 * M_PI);
  EXPECT_EQ(refine::wrap_pi(-20.0), -20.0 + 2 * M_PI + 2 * M_PI + 2 * M_PI);
  EXPECT_EQ(refine::wrap_pi(M_PI), M_PI);
  EXPECT_EQ(refine::wrap_pi(-M_PI), -M_PI);
  EXPECT_TRUE(std::isnan(refine::wrap_pi(std::nan(""))));
  EXPECT_TRUE(std::isinf(refine::wrap_pi(INFINITY)));
  // a proposal's rotation of 1e30 refines (the registration wraps b.ry - phi) in no time
  model::Config cfg;
  cfg.grid = {4, 8, 12};
  const geometry::Box3d b{1.5, 1.8, 4.2, 3.0, 1.7, 25.0, 1e30};
  std::vector<float> coords(18, 0.5f), ncf(9 * 8 * 12, 0.5f);
  for (int p = 0; p < 9; ++p) coords[2 * p] = 0.4f + 0.02f * p, coords[2 * p + 1] = 0.3f + 0.05f * p;
  const auto r = refine::refine_box(b, cfg, ncf.data(), coords.data());
  EXPECT_LE(std::fabs(r.ry), M_PI);
}

// LiDAR points of 000107 inside a labelled box must project inside that box's crops in both views.
TEST(GeometryRealFrames, LidarPointsInsideLabelsProjectInsideTheirCrops) {
  const std::string root = kitti_real() + "/training";
  if (!std::filesystem::exists(root + "/velodyne/000107.bin"))
    GTEST_SKIP() << "real KITTI frames not found at " << kitti_real()
                 << " (absent outside the development machines)";
  const auto calib = kitti::read_calib_file(root + "/calib/000107.txt");
  const auto labels = kitti::read_label_file(root + "/label_2/000107.txt");
  std::vector<float> raw;
  {
    std::ifstream f(root + "/velodyne/000107.bin", std::ios::binary | std::ios::ate);
    raw.resize(static_cast<size_t>(f.tellg()) / sizeof(float));
    f.seekg(0);
    f.read(reinterpret_cast<char*>(raw.data()), static_cast<std::streamsize>(raw.size() * sizeof(float)));
  }
  const model::Config cfg = model::Config::preset_named("paper");
  int cars = 0;
  for (const auto& o : labels) {
    if (o.type != "Car" && o.type != "Van") continue;
    geometry::Box3d b{o.h, o.w, o.l, o.x, o.y, o.z, o.ry};
    geometry::ViewGeometry g[2] = {geometry::view_geometry(b, cfg, calib.P[2]),
                                   geometry::view_geometry(b, cfg, calib.P[3])};
    if (geometry::check_view(g[0], 1242, 375) != geometry::ViewStatus::kOk) continue;
    const Eigen::Matrix3d Rinv = geometry::roi_basis(b.ry).transpose();
    int inside = 0, in_crop[2] = {0, 0};
    for (size_t i = 0; i + 3 < raw.size(); i += 4) {
      const Eigen::Vector4d v(raw[i], raw[i + 1], raw[i + 2], 1.0);
      const Eigen::Vector3d cam = calib.R0_rect * (calib.Tr_velo_to_cam * v);
      const Eigen::Vector3d loc = Rinv * (cam - geometry::roi_centre(b));  // (w, h, l) local
      if (std::fabs(loc.x()) > o.w / 2 || std::fabs(loc.y()) > o.h / 2 || std::fabs(loc.z()) > o.l / 2)
        continue;
      ++inside;
      for (int view = 0; view < 2; ++view) {
        const auto uv = geometry::project(calib.P[2 + view], cam).uv;
        const auto xy = g[view].affine.apply(uv);
        if (xy.x() >= 0 && xy.x() < cfg.crop && xy.y() >= 0 && xy.y() < cfg.crop) ++in_crop[view];
      }
    }
    if (inside < 20) continue;  // too few returns to say anything
    ++cars;
    EXPECT_EQ(in_crop[0], inside) << "label at x=" << o.x << " z=" << o.z;
    EXPECT_EQ(in_crop[1], inside) << "label at x=" << o.x << " z=" << o.z;
  }
  EXPECT_GE(cars, 1) << "no labelled car of 000107 has LiDAR points inside";
  std::printf("000107: %d labelled cars with >= 20 LiDAR points, all inside both crops\n", cars);
}

// Every labelled car of 000107 and 007322: its 3D box projected with P2 agrees with its 2D label box, and
// both lie inside the left crop; in the right view the projected box lies inside the right crop.
TEST(GeometryRealFrames, LabelledCarsSitInsideBothCrops) {
  const std::string root = kitti_real() + "/training";
  if (!std::filesystem::exists(root + "/label_2/007322.txt"))
    GTEST_SKIP() << "real KITTI frames not found at " << kitti_real()
                 << " (absent outside the development machines)";
  const model::Config cfg = model::Config::preset_named("paper");
  int cars = 0;
  for (const char* id : {"000107", "007322"}) {
    const auto calib = kitti::read_calib_file(root + "/calib/" + id + ".txt");
    const cv::Mat img = cv::imread(root + "/image_2/" + id + ".png");
    for (const auto& o : kitti::read_label_file(root + "/label_2/" + id + ".txt")) {
      if (o.type != "Car") continue;
      SCOPED_TRACE(std::string(id) + " car at z=" + std::to_string(o.z));
      const geometry::Box3d b{o.h, o.w, o.l, o.x, o.y, o.z, o.ry};
      const auto pts = geometry::box_points(b);
      for (int v = 0; v < 2; ++v) {
        const auto g = geometry::view_geometry(b, cfg, calib.P[2 + v]);
        ASSERT_EQ(geometry::check_view(g, img.cols, img.rows), geometry::ViewStatus::kOk);
        double u0 = 1e9, v0 = 1e9, u1 = -1e9, v1 = -1e9;
        for (int p = 1; p < 9; ++p) {
          const auto uv = geometry::project(calib.P[2 + v], pts[p]).uv;
          const auto xy = g.affine.apply(uv);
          EXPECT_TRUE(xy.x() > 0 && xy.x() < cfg.crop && xy.y() > 0 && xy.y() < cfg.crop) << "corner " << p;
          u0 = std::min(u0, uv.x()), u1 = std::max(u1, uv.x()), v0 = std::min(v0, uv.y()),
          v1 = std::max(v1, uv.y());
        }
        if (v == 1) continue;
        // Clipped to the image, the projected box and the label's 2D box overlap (IoU) by more than 0.7.
        u0 = std::max(u0, 0.0), v0 = std::max(v0, 0.0), u1 = std::min(u1, img.cols - 1.0),
        v1 = std::min(v1, img.rows - 1.0);
        const double iw = std::min(u1, o.box2d[2]) - std::max(u0, o.box2d[0]);
        const double ih = std::min(v1, o.box2d[3]) - std::max(v0, o.box2d[1]);
        const double inter = std::max(0.0, iw) * std::max(0.0, ih);
        const double uni =
            (u1 - u0) * (v1 - v0) + (o.box2d[2] - o.box2d[0]) * (o.box2d[3] - o.box2d[1]) - inter;
        EXPECT_GT(inter / uni, 0.7);
      }
      ++cars;
    }
  }
  EXPECT_EQ(cars, 8);
}

// Regression: an image with a side of 32767 pixels or more made OpenCV's warpAffine terminate the process (its
// assertion fires inside a parallel region); crop_image refuses it with an snvc::Error instead.
TEST(Geometry, CropOfAnImageTooTallForOpenCvIsAnError) {
  const cv::Mat tall(40000, 2, CV_8UC3, cv::Scalar(1, 2, 3));
  geometry::CropAffine M;
  M.m = {1, 0, 0, 0, 1, 0};
  try {
    geometry::crop_image(tall, M, 16);
    ADD_FAILURE() << "no error";
  } catch (const snvc::Error& e) {
    EXPECT_NE(std::string(e.what()).find("2x40000 pixels"), std::string::npos) << e.what();
  }
  const cv::Mat ok(32766, 2, CV_8UC3, cv::Scalar(1, 2, 3));
  EXPECT_EQ(geometry::crop_image(ok, M, 16).size(), cv::Size(16, 16));
}
