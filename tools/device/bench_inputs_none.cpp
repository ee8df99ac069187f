// The GPU benchmark kit's stand-in for tools/snvc/bench_inputs_frames.cpp: the kit has no image decoding (no
// OpenCV), so V-A's inputs come only from the .npy files `snvc bench model --save-inputs` wrote elsewhere.
#include "bench_inputs.hpp"
#include "snvc/error.hpp"

namespace snvc::cli {

refine::SampleInputs bench_inputs_from_frames(const model::Config&, const std::string& training_dir, int) {
  throw Error("bench model: this build (snvc-kit) cannot read frames (" +
              (training_dir.empty() ? std::string("the bundled sample") : training_dir) +
              "); give --load-inputs DIR with the .npy files `snvc bench model --save-inputs DIR` writes");
}

}  // namespace snvc::cli
