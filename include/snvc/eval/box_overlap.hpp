// Box overlaps of the KITTI object benchmark, defined as the official devkit defines them
// (evaluate_object.cpp / evaluate_object_3d_offline.cpp):
//  - image: axis-aligned 2D boxes (left, top, right, bottom) in pixels;
//  - bird's-eye view (BEV): rotated rectangles in the camera x-z plane, centre (x, z), length l along the
//    heading (cos ry, -sin ry), width w across it; the intersection is exact (convex polygon clipping);
//  - 3D: BEV intersection area x vertical overlap, where a box spans y in [y - h, y] (y is the bottom
//    centre, camera y points down).
#pragma once
#include <array>

#include "snvc/kitti/label.hpp"

namespace snvc::eval {

// What the intersection is divided by (the devkit's `criterion`).
enum class Overlap {
  kUnion,      // intersection over union (criterion -1)
  kFirstBox,   // intersection over the area / volume of the first box, the detection (criterion 0; DontCare)
  kSecondBox,  // intersection over the second box (criterion 1)
};

using Point2 = std::array<double, 2>;
using Quad = std::array<Point2, 4>;

// The four BEV corners (x, z) of a box, in the devkit's order: (l/2, w/2), (l/2, -w/2), (-l/2, -w/2),
// (-l/2, w/2), rotated by [[cos ry, sin ry], [-sin ry, cos ry]] and moved to (x, z).
Quad bev_corners(double x, double z, double l, double w, double ry);
Quad bev_corners(const kitti::Object& o);

// Signed area of a polygon given counter-clockwise (positive) or clockwise (negative).
double signed_area(const Point2* pts, int n);

// Exact area of the intersection of two convex quadrilaterals (either orientation).
double convex_quad_intersection_area(const Quad& a, const Quad& b);

// The devkit's three overlap functions; `a` is the detection, `b` the ground truth (or DontCare area).
double image_overlap(const kitti::Object& a, const kitti::Object& b, Overlap criterion = Overlap::kUnion);
double bev_overlap(const kitti::Object& a, const kitti::Object& b, Overlap criterion = Overlap::kUnion);
double box3d_overlap(const kitti::Object& a, const kitti::Object& b, Overlap criterion = Overlap::kUnion);

}  // namespace snvc::eval
