// The left colour camera of KITTI's 2011_09_26 drive (its calib P2), for a 1242 x 375 image: the view that
// geometry and tracking tests project into.
#pragma once
#include "snvc/geometry/roi.hpp"

namespace test {

inline snvc::geometry::Mat34 kitti_p2() {
  snvc::geometry::Mat34 P;
  P << 721.5377, 0, 609.5593, 44.85728, 0, 721.5377, 172.854, 0.2163791, 0, 0, 1, 0.002745884;
  return P;
}

}  // namespace test
