#include <algorithm>
#include <filesystem>

#include "bench_inputs.hpp"
#include "snvc/error.hpp"

namespace snvc::cli {

refine::SampleInputs bench_inputs_from_frames(const model::Config& cfg, const std::string& training_dir, int n) {
  std::vector<std::string> frames;
  if (!std::filesystem::is_directory(training_dir + "/label_2"))
    throw Error("bench model: --inputs " + training_dir + " has no label_2 folder (a KITTI split folder is needed)");
  for (const auto& e : std::filesystem::directory_iterator(training_dir + "/label_2"))
    if (e.path().extension() == ".txt") frames.push_back(e.path().stem().string());
  std::sort(frames.begin(), frames.end());
  return refine::sample_inputs(cfg, training_dir, frames, n);
}

}  // namespace snvc::cli
