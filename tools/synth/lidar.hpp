// Simulated 64-beam LiDAR (Velodyne HDL-64E pattern as in KITTI): ray casting of the scene's triangles.
#pragma once
#include <vector>

#include "scene.hpp"

namespace snvc::synth {

struct LidarPattern {
  double az_half_deg =
      45.0;  // azimuths within +-az_half of straight ahead (the scene exists in the camera's view)
  double az_step_deg = 0.1728;  // ~2083 firings per revolution, as the HDL-64E at 10 Hz
  double max_range = 120.0;
};

// The 64 beam elevations (degrees): 32 from +2.0 down to -8.33 (1/3 deg apart), 32 from -8.83 to -24.33 (1/2
// deg).
std::vector<double> hdl64_elevations();

// Point cloud in the Velodyne frame of scene.calib: x y z reflectance, interleaved float32.
std::vector<float> cast_lidar(const Scene& scene, const LidarPattern& pattern = {});

}  // namespace snvc::synth
