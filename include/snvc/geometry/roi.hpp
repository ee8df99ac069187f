// Geometry of one proposal's region of interest (docs/spec/va_model.md §0, §2.2-§2.5, §4.3), host side, double
// precision:
//   the RoI centre and basis, the 9 box points (centre + 8 corners, §4.3 order), the crop cuboid (grid_range
//   dims, centred on the RoI centre), its projection with a view's 3x4 matrix (P2 left, P3 right), the crop
//   affine (enlarge 1.1, square output), the crop itself (OpenCV warpAffine, bilinear, black border, RGB,
//   mean/std) and every grid point as a grid_sample coordinate (align_corners=False) of that crop.
#pragma once
#include <Eigen/Core>
#include <array>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "snvc/kitti/label.hpp"
#include "snvc/model/config.hpp"

namespace snvc::geometry {

using Mat34 = Eigen::Matrix<double, 3, 4>;

// A KITTI 3D box: dimensions (metres), bottom-centre location (camera frame: x right, y down, z forward), ry.
struct Box3d {
  double h = 0, w = 0, l = 0;
  double x = 0, y = 0, z = 0;  // y is the bottom of the box (KITTI)
  double ry = 0;
};
// A KITTI label's 3D box (h, w, l, x, y, z, ry).
Box3d box_of(const kitti::Object& o);

// Geometric centre c = (x, y - h/2, z).
Eigen::Vector3d roi_centre(const Box3d& b);
// B(ry) = R_y(ry + pi/2): columns e_w = (-sin, 0, -cos), e_h = (0, 1, 0), e_l = (cos, 0, -sin).
Eigen::Matrix3d roi_basis(double ry);
// The 9 points of §4.3 (0 centre, 1..8 corners front/rear, left/right, top/bottom) in camera coordinates.
std::array<Eigen::Vector3d, 9> box_points(const Box3d& b);
// The cuboid whose projection places the crops (§2.3): dims grid_range = [H_r, W_r, L_r], the proposal's ry,
// centred at the proposal's centre.
Box3d crop_cuboid(const Box3d& b, const model::Config& cfg);
// numpy.linspace(lo, hi, n)[i] (the last value is exactly hi).
double linspace_at(double lo, double hi, int n, int i);
// Grid point (i, j, k) in camera coordinates: c + x_j e_w + y_i e_h + z_k e_l.
Eigen::Vector3d grid_point(const Box3d& b, const model::Config& cfg, int i, int j, int k);

// The metric extent of M's geometric volume GV [C, Z, Y, X] (camera coordinates, metres): voxel centres
// X = x[0] + vx (ix + 0.5), Y = y[1] - vy (iy + 0.5), Z = z[1] - vz (iz + 0.5) (docs/spec/main_scale.md §14).
struct VolumeRange {
  std::array<double, 2> x{}, y{}, z{};
};
// V-S's sampling grid: every grid point's grid_sample coordinates (n_x, n_y, n_z) in GV (align_corners false),
//   n_x = 2 (X - x0) / (x1 - x0) - 1, n_y = 2 (y1 - Y) / (y1 - y0) - 1, n_z = 2 (z1 - Z) / (z1 - z0) - 1,
// point order (i N_w + j) N_l + k; out: 3 P floats.
void gv_grid(const Box3d& b, const model::Config& cfg, const VolumeRange& gv, float* out);

// Perspective projection [u', v', w'] = P [X, 1]; `depth` is w'.
struct Projected {
  Eigen::Vector2d uv;
  double depth = 0;
};
Projected project(const Mat34& P, const Eigen::Vector3d& X);

// The crop affine of §2.4: crop pixel = m * (u, v, 1), m row-major 2x3. Nominally a pure scale + translation, but
// built the official way (crop_affine), whose float32 points leave x and y scales unequal in the last digits and the
// translation off by up to ~2e-3 px; OpenCV's warpAffine quantises to 1/32 px, so only the same matrix gives the
// same crop as the official code.
struct CropAffine {
  std::array<double, 6> m{1, 0, 0, 0, 1, 0};
  Eigen::Vector2d apply(const Eigen::Vector2d& uv) const {
    return {m[0] * uv.x() + m[1] * uv.y() + m[2], m[3] * uv.x() + m[4] * uv.y() + m[5]};
  }
  Eigen::Vector2d inverse(const Eigen::Vector2d& xy) const;
  cv::Mat matrix() const;  // 2x3 CV_64F, for cv::warpAffine
};
// From the projected points, as the official `kpts2cs` + `get_affine_transform(absolute=True)`: the points' box
// (centre, size = enlarge x extent) fixed to the aspect out_h/out_w, then cv::getAffineTransform of three float32
// point pairs: the centre -> the crop's centre, the centre moved up by half the width -> the top middle, and that
// point turned by 90 degrees about the second. Throws snvc::Error when the points have no extent.
CropAffine crop_affine(const std::vector<Eigen::Vector2d>& uv, int out_w, int out_h, double enlarge = 1.1);

// Everything one view needs for one proposal.
struct ViewGeometry {
  std::array<Projected, 9> cuboid;  // the crop cuboid's 9 points projected
  CropAffine affine;
  double min_depth = 0;  // smallest w' among the cuboid's 9 points and the 8 corners of the grid's extent
  std::array<double, 4> bbox{};  // u_min, v_min, u_max, v_max of the projected cuboid (image pixels)
  bool projectable = false;      // every projection finite, with an extent (else no affine: kNotProjectable)
};
ViewGeometry view_geometry(const Box3d& b, const model::Config& cfg, const Mat34& P);

// Why a proposal cannot be refined in a view (kOk when it can).
enum class ViewStatus { kOk, kBehindCamera, kOutsideImage, kNotProjectable };
// Behind: a cuboid point or grid corner has depth w' < kMinDepth. Outside: the projected cuboid's box does
// not overlap the image [0, width) x [0, height). Not projectable: a projected point is not finite or the points
// have no extent (coordinates like 1e308 overflow the projection); no crop affine exists then.
constexpr double kMinDepth = 0.1;
ViewStatus check_view(const ViewGeometry& g, int image_width, int image_height);
const char* view_status_name(ViewStatus s);

// grid_sample coordinates of every grid point in this view, P = N_h N_w N_l points in (i, j, k) C order,
// written as (x_n, y_n) pairs into out[2P]: x_n = (a u + t_x) / S * 2 - 1 (same for y), align_corners=False.
void grid_coordinates(const Box3d& b, const model::Config& cfg, const Mat34& P, const CropAffine& M,
                      float* out);

// The crop of an 8-bit RGB image (CV_8UC3): warpAffine, bilinear, constant black border, S x S.
cv::Mat crop_image(const cv::Mat& rgb, const CropAffine& M, int size);
// (crop / 255 - mean) / std per RGB channel, CHW float32, into out[3 S S].
void normalise_crop(const cv::Mat& crop_rgb, const model::Config& cfg, float* out);

}  // namespace snvc::geometry
