// The image box of a KITTI 3D box: its 8 corners projected with a view's 3x4 matrix (P2 for the left image).
#pragma once
#include <array>

#include "snvc/geometry/roi.hpp"
#include "snvc/kitti/label.hpp"

namespace snvc::geometry {

struct ImageBox {
  std::array<double, 4> box{};  // left, top, right, bottom, clipped to [0, width - 1] x [0, height - 1]
  // Some corner lies in front of the camera (depth > 1e-6) and the unclipped box overlaps [0, width) x [0, height).
  bool visible = false;
};

// Corners behind the camera (depth <= 1e-6) are left out; with none in front the box is {0, 0, 0, 0}.
ImageBox image_box(const kitti::Object& o, const Mat34& P, int width, int height);

}  // namespace snvc::geometry
