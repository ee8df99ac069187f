// V-A network inputs built from real frames, for benchmarks: the Car labels of a KITTI-layout folder's frames
// (split order, then label order), each box's crops and grid coordinates exactly as `snvc refine` builds them,
// repeated cyclically up to n proposals, so that the network samples its features in real proposals' patterns.
#pragma once
#include <string>
#include <vector>

#include "snvc/model/config.hpp"

namespace snvc::refine {

struct SampleInputs {
  std::vector<float> crops[2];  // per view (0 left / P2, 1 right / P3): [n, 3, S, S] normalised RGB
  std::vector<float> grids[2];  // per view: [n, P, 2] grid_sample coordinates
  int distinct = 0;             // distinct boxes among the n (the rest repeat them)
  int frames = 0;               // frames those boxes came from
};

// training_dir holds image_2, image_3, calib, label_2; ids are frame ids read in order until n boxes that both
// views see are found (fewer: the found ones repeat). Throws snvc::Error naming the folder when none is usable.
SampleInputs sample_inputs(const model::Config& cfg, const std::string& training_dir,
                           const std::vector<std::string>& ids, int n);

}  // namespace snvc::refine
