// Template part of render.hpp: the triangle setup and scan conversion shared by every raster pass.
#pragma once
#include <algorithm>
#include <cmath>

namespace snvc::synth::detail {

constexpr double kNear = 0.05;  // near plane, metres (w of the projection)

struct ClipVert {
  double x, y, w;
};

// Clips triangle (in homogeneous canvas coordinates) against w >= kNear; returns up to 4 vertices.
inline int clip_near(const ClipVert in[3], ClipVert out[4]) {
  int n = 0;
  for (int i = 0; i < 3; ++i) {
    const ClipVert& a = in[i];
    const ClipVert& b = in[(i + 1) % 3];
    const bool ia = a.w >= kNear, ib = b.w >= kNear;
    if (ia) out[n++] = a;
    if (ia != ib) {
      const double t = (kNear - a.w) / (b.w - a.w);
      out[n++] = {a.x + t * (b.x - a.x), a.y + t * (b.y - a.y), kNear};
    }
  }
  return n;
}

// Scan-converts one screen triangle; fn(x, y, inv_w) for covered pixel centres.
template <class Fn>
void scan_triangle(const ClipVert& A, const ClipVert& B, const ClipVert& C, int W, int H, Fn&& fn) {
  const double ax = A.x / A.w, ay = A.y / A.w, bx = B.x / B.w, by = B.y / B.w, cx = C.x / C.w, cy = C.y / C.w;
  double area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
  if (std::fabs(area) < 1e-12) return;
  const int x0 = std::max(0, static_cast<int>(std::ceil(std::min({ax, bx, cx}))));
  const int x1 = std::min(W - 1, static_cast<int>(std::floor(std::max({ax, bx, cx}))));
  const int y0 = std::max(0, static_cast<int>(std::ceil(std::min({ay, by, cy}))));
  const int y1 = std::min(H - 1, static_cast<int>(std::floor(std::max({ay, by, cy}))));
  if (x0 > x1 || y0 > y1) return;
  const double s = area > 0 ? 1.0 : -1.0;
  area *= s;
  // Edge functions e_i(x, y) = a_i x + b_i y + c_i, positive inside; e0 opposite A, etc.
  const double a0 = s * (by - cy), b0 = s * (cx - bx), c0 = s * (bx * cy - cx * by);
  const double a1 = s * (cy - ay), b1 = s * (ax - cx), c1 = s * (cx * ay - ax * cy);
  const double a2 = s * (ay - by), b2 = s * (bx - ax), c2 = s * (ax * by - bx * ay);
  const double iwa = 1.0 / A.w / area, iwb = 1.0 / B.w / area, iwc = 1.0 / C.w / area;
  for (int y = y0; y <= y1; ++y) {
    double e0 = a0 * x0 + b0 * y + c0, e1 = a1 * x0 + b1 * y + c1, e2 = a2 * x0 + b2 * y + c2;
    for (int x = x0; x <= x1; ++x, e0 += a0, e1 += a1, e2 += a2) {
      if (e0 < 0 || e1 < 0 || e2 < 0) continue;
      fn(x, y, static_cast<float>(e0 * iwa + e1 * iwb + e2 * iwc));
    }
  }
}

// Projects, culls and clips triangle t for camera cam; fn(x, y, inv_w) per covered pixel.
template <class Fn>
void raster_tri(const Tri& t, const Camera& cam, Fn&& fn) {
  const Eigen::Vector3d p0 = t.p[0].cast<double>();
  if (t.n.cast<double>().dot(cam.centre - p0) <= 0) return;  // back face
  ClipVert v[3];
  int inside = 0;
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d q = cam.P.leftCols<3>() * t.p[i].cast<double>() + cam.P.col(3);
    v[i] = {q.x(), q.y(), q.z()};
    inside += q.z() >= kNear;
  }
  if (inside == 0) return;
  if (inside == 3) {
    scan_triangle(v[0], v[1], v[2], cam.width, cam.height, fn);
    return;
  }
  ClipVert c[4];
  const int n = clip_near(v, c);
  for (int i = 1; i + 1 < n; ++i) scan_triangle(c[0], c[i], c[i + 1], cam.width, cam.height, fn);
}

}  // namespace snvc::synth::detail

namespace snvc::synth {

template <class Fn>
void for_each_covered(const std::vector<Tri>& tris, const Camera& cam, int begin, int end, Fn&& fn) {
  if (end < 0) end = static_cast<int>(tris.size());
  for (int i = begin; i < end; ++i)
    detail::raster_tri(tris[static_cast<size_t>(i)], cam, [&](int x, int y, float) { fn(x, y); });
}

}  // namespace snvc::synth
