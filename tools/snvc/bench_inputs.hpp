// Where `snvc bench model` gets V-A's inputs from a KITTI split folder (the Car boxes' crops and grids, as snvc
// refine builds them). A separate unit so that a build without image decoding (tools/device: the GPU benchmark
// kit, which has no OpenCV) links its own version, which reads only --load-inputs.
#pragma once
#include <string>

#include "snvc/model/config.hpp"
#include "snvc/refine/sample_inputs.hpp"

namespace snvc::cli {

// The inputs of n proposals from the frames of `training_dir` (image_2, image_3, calib, label_2).
refine::SampleInputs bench_inputs_from_frames(const model::Config& cfg, const std::string& training_dir, int n);

}  // namespace snvc::cli
