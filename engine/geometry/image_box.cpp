#include "snvc/geometry/image_box.hpp"

#include <algorithm>
#include <cmath>

namespace snvc::geometry {

ImageBox image_box(const kitti::Object& o, const Mat34& P, int width, int height) {
  const double cr = std::cos(o.ry), sr = std::sin(o.ry);
  double u0 = 1e30, v0 = 1e30, u1 = -1e30, v1 = -1e30;
  for (int k = 0; k < 8; ++k) {
    // Corner offsets in the box frame: +-l/2 along the heading, +-w/2 across it, y from the bottom (0) to the top (-h).
    const double xo = (k & 1 ? -0.5 : 0.5) * o.l, zo = (k & 2 ? -0.5 : 0.5) * o.w, yo = k & 4 ? -o.h : 0.0;
    const Eigen::Vector4d p(o.x + cr * xo + sr * zo, o.y + yo, o.z - sr * xo + cr * zo, 1.0);
    const Eigen::Vector3d q = P * p;
    if (q[2] <= 1e-6) continue;  // behind the camera: not part of the image box
    u0 = std::min(u0, q[0] / q[2]), u1 = std::max(u1, q[0] / q[2]);
    v0 = std::min(v0, q[1] / q[2]), v1 = std::max(v1, q[1] / q[2]);
  }
  ImageBox out;
  if (u0 > u1) return out;
  out.visible = u1 >= 0 && u0 < width && v1 >= 0 && v0 < height;
  auto clip = [](double v, double hi) { return std::clamp(v, 0.0, hi); };
  out.box = {clip(u0, width - 1.0), clip(v0, height - 1.0), clip(u1, width - 1.0), clip(v1, height - 1.0)};
  return out;
}

}  // namespace snvc::geometry
