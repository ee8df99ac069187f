// KITTI velodyne scans (velodyne/*.bin): float32 records x, y, z, reflectance in the velodyne frame.
#pragma once
#include <Eigen/Core>
#include <string>
#include <vector>

#include "snvc/kitti/calib.hpp"

namespace snvc::kitti {

// The scan's points in the rectified camera frame: R0_rect (Tr_velo_to_cam [x y z 1]). Errors (InputError naming
// the file): unreadable, a size that is not a whole number of 16-byte records, no Tr_velo_to_cam in calib.
std::vector<Eigen::Vector3d> read_velodyne_rect(const std::string& path, const Calib& calib);

}  // namespace snvc::kitti
