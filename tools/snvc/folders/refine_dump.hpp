// --dump: pictures of what the model saw and did for one proposal (PNG files):
//   <stem>_left.png, <stem>_right.png: the network's input crops (scaled up to >= 256 px, nearest) with
//     the projected RoI (green: the grid's extent), the proposal (yellow) and, when the filter passed, the
//     refined box (red); the cross marks the box's front face
//   <stem>_parts.png: the 9 raw part maps (rows: the l axis, k = 0 at the top; columns: the w axis), each
//     scaled to its own min..max, with the predicted part position (white cross) and the part's confidence
#pragma once
#include <opencv2/core.hpp>
#include <string>

#include "snvc/geometry/roi.hpp"
#include "snvc/model/config.hpp"
#include "snvc/refine/postprocess.hpp"

namespace snvc::refine {

struct DumpInput {
  const model::Config& cfg;
  geometry::Box3d box;
  Refinement result;
  geometry::ViewGeometry view[2];
  cv::Mat crop[2];       // RGB uint8, S x S
  const float* ncf;      // [9, N_l, N_w]
  const float* coords;   // [9, 2]
  geometry::Mat34 P[2];  // P2, P3
};

void dump_proposal(const std::string& stem, const DumpInput& d);

}  // namespace snvc::refine
