// KITTI calibration files (calib/*.txt): P0..P3 (3x4), R0_rect (3x3), Tr_velo_to_cam, Tr_imu_to_velo (3x4).
#pragma once
#include <Eigen/Core>
#include <string>

namespace snvc::kitti {

struct Calib {
  Eigen::Matrix<double, 3, 4> P[4];                 // rectified projections; P2 = left colour, P3 = right colour
  Eigen::Matrix3d R0_rect = Eigen::Matrix3d::Identity();
  Eigen::Matrix<double, 3, 4> Tr_velo_to_cam = Eigen::Matrix<double, 3, 4>::Zero();
  Eigen::Matrix<double, 3, 4> Tr_imu_to_velo = Eigen::Matrix<double, 3, 4>::Zero();
  bool has_velo = false;  // Tr_velo_to_cam present
  bool has_imu = false;

  // Stereo baseline of the colour pair, metres: (P2[0,3] - P3[0,3]) / fx.
  double baseline() const { return (P[2](0, 3) - P[3](0, 3)) / P[2](0, 0); }
};

// Strict reader: P0..P3 and R0_rect are required; every value must parse; errors name file and line.
Calib read_calib_file(const std::string& path);
// The same for a file's text; `path` only names it in errors.
Calib parse_calib_text(const std::string& text, const std::string& path);

// Writes the file in KITTI's layout (12 or 9 numbers per key, %.12e), atomically.
void write_calib_file(const std::string& path, const Calib& c);

}  // namespace snvc::kitti
