#include "snvc/kitti/velodyne.hpp"

#include <fstream>

#include "snvc/error.hpp"

namespace snvc::kitti {

std::vector<Eigen::Vector3d> read_velodyne_rect(const std::string& path, const Calib& calib) {
  if (!calib.has_velo) throw InputError(path, 0, "the calibration has no Tr_velo_to_cam");
  std::ifstream f(path, std::ios::binary | std::ios::ate);
  if (!f) throw InputError(path, 0, "cannot read the velodyne scan");
  const auto n = static_cast<size_t>(f.tellg());
  if (n % 16 != 0) throw InputError(path, 0, "size is not a multiple of 16 bytes (x y z r float32 records)");
  std::vector<float> v(n / 4);
  f.seekg(0);
  f.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(n));
  if (!f) throw InputError(path, 0, "short read of the velodyne scan");
  const Eigen::Matrix3d R = calib.R0_rect * calib.Tr_velo_to_cam.leftCols<3>();
  const Eigen::Vector3d t = calib.R0_rect * calib.Tr_velo_to_cam.col(3);
  std::vector<Eigen::Vector3d> out;
  out.reserve(v.size() / 4);
  for (size_t i = 0; i + 3 < v.size(); i += 4) out.push_back(R * Eigen::Vector3d(v[i], v[i + 1], v[i + 2]) + t);
  return out;
}

}  // namespace snvc::kitti
