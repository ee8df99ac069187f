// Picture of a KITTI frame with its labels drawn: 3D boxes (projected with P2, coloured by occlusion level),
// 2D boxes, DontCare regions, and optionally the LiDAR points coloured by depth. Works on any KITTI-layout
// folder.
#pragma once
#include <opencv2/core.hpp>
#include <string>

namespace snvc::synth {

// split_dir: e.g. DIR/training; id: frame number. Throws snvc::Error / InputError on missing or bad files.
cv::Mat draw_frame(const std::string& split_dir, int id, bool lidar);

}  // namespace snvc::synth
