// kitti::read_velodyne_rect and kitti::read_split_file: values and errors naming the file (and line).
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <functional>
#include <fstream>
#include <string>

#include "snvc/error.hpp"
#include "snvc/kitti/split.hpp"
#include "snvc/kitti/velodyne.hpp"

namespace fs = std::filesystem;

namespace {
fs::path temp(const std::string& name) {
  return fs::temp_directory_path() / ("snvc_kitti_" + name + "_" + std::to_string(::getpid()));
}
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const snvc::Error& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(Velodyne, PointsInTheRectifiedFrame) {
  snvc::kitti::Calib c;
  c.has_velo = true;
  // velodyne x forward, y left, z up -> camera x right, y down, z forward, 0.3 m offset along camera z.
  c.Tr_velo_to_cam << 0, -1, 0, 0, 0, 0, -1, 0, 1, 0, 0, 0.3;
  c.R0_rect = Eigen::Matrix3d::Identity();
  const fs::path p = temp("scan.bin");
  const float rec[8] = {10, 2, -1, 0.5f, 4, -3, 0.5f, 0.1f};
  std::ofstream(p, std::ios::binary).write(reinterpret_cast<const char*>(rec), sizeof rec);
  const auto pts = snvc::kitti::read_velodyne_rect(p.string(), c);
  ASSERT_EQ(pts.size(), 2u);
  EXPECT_NEAR((pts[0] - Eigen::Vector3d(-2, 1, 10.3)).norm(), 0, 1e-6);
  EXPECT_NEAR((pts[1] - Eigen::Vector3d(3, -0.5, 4.3)).norm(), 0, 1e-6);
  std::ofstream(p, std::ios::binary).write(reinterpret_cast<const char*>(rec), 20);  // a record and a bit
  EXPECT_NE(error_of([&] { snvc::kitti::read_velodyne_rect(p.string(), c); }).find(p.string() + ": size"),
            std::string::npos);
  fs::remove(p);
}

TEST(SplitFile, IdsInOrderAndErrorsWithLine) {
  const fs::path p = temp("split.txt");
  std::ofstream(p) << "000007\n\n000002\r\n";
  EXPECT_EQ(snvc::kitti::read_split_file(p.string()), (std::vector<std::string>{"000007", "000002"}));
  std::ofstream(p) << "000001\n000002 000003\n";
  EXPECT_NE(error_of([&] { snvc::kitti::read_split_file(p.string()); }).find(p.string() + ":2: expected one"),
            std::string::npos);
  std::ofstream(p) << "\n";
  EXPECT_NE(error_of([&] { snvc::kitti::read_split_file(p.string()); }).find("lists no frames"), std::string::npos);
  fs::remove(p);
  EXPECT_NE(error_of([&] { snvc::kitti::read_split_file(p.string()); }).find("not found"), std::string::npos);
}
