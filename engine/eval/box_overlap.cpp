#include "snvc/eval/box_overlap.hpp"

#include <algorithm>
#include <cmath>

namespace snvc::eval {

namespace {

double cross(const Point2& o, const Point2& a, const Point2& b) {
  return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
}

// Largest distance of a corner from the quad's first-to-third-corner midpoint (its centre).
double circumradius(const Quad& q, Point2& centre) {
  centre = {(q[0][0] + q[2][0]) * 0.5, (q[0][1] + q[2][1]) * 0.5};
  double r2 = 0;
  for (const auto& p : q) {
    const double dx = p[0] - centre[0], dy = p[1] - centre[1];
    r2 = std::max(r2, dx * dx + dy * dy);
  }
  return std::sqrt(r2);
}

double divide(double inter, double a, double b, Overlap criterion) {
  switch (criterion) {
    case Overlap::kUnion:
      return inter / (a + b - inter);
    case Overlap::kFirstBox:
      return inter / a;
    case Overlap::kSecondBox:
      return inter / b;
  }
  return -1;
}

}  // namespace

Quad bev_corners(double x, double z, double l, double w, double ry) {
  const double c = std::cos(ry), s = std::sin(ry);
  const double dl[4] = {l / 2, l / 2, -l / 2, -l / 2};
  const double dw[4] = {w / 2, -w / 2, -w / 2, w / 2};
  Quad q;
  for (int i = 0; i < 4; ++i) q[i] = {c * dl[i] + s * dw[i] + x, -s * dl[i] + c * dw[i] + z};
  return q;
}

Quad bev_corners(const kitti::Object& o) { return bev_corners(o.x, o.z, o.l, o.w, o.ry); }

double signed_area(const Point2* pts, int n) {
  double a = 0;
  for (int i = 0; i < n; ++i) {
    const Point2& p = pts[i];
    const Point2& q = pts[(i + 1) % n];
    a += p[0] * q[1] - q[0] * p[1];
  }
  return 0.5 * a;
}

double convex_quad_intersection_area(const Quad& a_in, const Quad& b_in) {
  Point2 ca, cb;
  const double ra = circumradius(a_in, ca), rb = circumradius(b_in, cb);
  const double dx = ca[0] - cb[0], dy = ca[1] - cb[1];
  if (dx * dx + dy * dy > (ra + rb) * (ra + rb)) return 0.0;  // circumcircles apart: cannot intersect

  // Both counter-clockwise.
  Quad a = a_in, b = b_in;
  if (signed_area(a.data(), 4) < 0) std::reverse(a.begin(), a.end());
  if (signed_area(b.data(), 4) < 0) std::reverse(b.begin(), b.end());

  // Sutherland-Hodgman: clip polygon `a` by each edge of `b` (keep the left side). A convex quad clipped by
  // four half-planes has at most 8 vertices; 16 leaves room for duplicated points on shared edges.
  Point2 buf[2][16];
  int n = 4;
  for (int i = 0; i < 4; ++i) buf[0][i] = a[i];
  int cur = 0;
  for (int e = 0; e < 4 && n > 0; ++e) {
    const Point2& p = b[e];
    const Point2& q = b[(e + 1) % 4];
    const Point2* in = buf[cur];
    Point2* out = buf[1 - cur];
    int m = 0;
    for (int i = 0; i < n; ++i) {
      const Point2& s = in[i];
      const Point2& t = in[(i + 1) % n];
      const double ds = cross(p, q, s), dt = cross(p, q, t);
      if (ds >= 0) {
        if (m < 16) out[m++] = s;
        if (dt < 0) {  // leaves the half-plane between s and t
          const double k = ds / (ds - dt);
          if (m < 16) out[m++] = {s[0] + k * (t[0] - s[0]), s[1] + k * (t[1] - s[1])};
        }
      } else if (dt >= 0) {  // enters the half-plane between s and t
        const double k = ds / (ds - dt);
        if (m < 16) out[m++] = {s[0] + k * (t[0] - s[0]), s[1] + k * (t[1] - s[1])};
      }
    }
    n = m;
    cur = 1 - cur;
  }
  if (n < 3) return 0.0;
  return std::max(0.0, signed_area(buf[cur], n));
}

double image_overlap(const kitti::Object& a, const kitti::Object& b, Overlap criterion) {
  const double x1 = std::max(a.box2d[0], b.box2d[0]);
  const double y1 = std::max(a.box2d[1], b.box2d[1]);
  const double x2 = std::min(a.box2d[2], b.box2d[2]);
  const double y2 = std::min(a.box2d[3], b.box2d[3]);
  const double w = x2 - x1, h = y2 - y1;
  if (w <= 0 || h <= 0) return 0;
  const double inter = w * h;
  const double area_a = (a.box2d[2] - a.box2d[0]) * (a.box2d[3] - a.box2d[1]);
  const double area_b = (b.box2d[2] - b.box2d[0]) * (b.box2d[3] - b.box2d[1]);
  return divide(inter, area_a, area_b, criterion);
}

double bev_overlap(const kitti::Object& a, const kitti::Object& b, Overlap criterion) {
  const Quad qa = bev_corners(a), qb = bev_corners(b);
  const double inter = convex_quad_intersection_area(qa, qb);
  return divide(inter, std::abs(signed_area(qa.data(), 4)), std::abs(signed_area(qb.data(), 4)), criterion);
}

double box3d_overlap(const kitti::Object& a, const kitti::Object& b, Overlap criterion) {
  const double inter_area = convex_quad_intersection_area(bev_corners(a), bev_corners(b));
  const double ymax = std::min(a.y, b.y);
  const double ymin = std::max(a.y - a.h, b.y - b.h);
  const double inter = inter_area * std::max(0.0, ymax - ymin);
  return divide(inter, a.h * a.l * a.w, b.h * b.l * b.w, criterion);
}

}  // namespace snvc::eval
