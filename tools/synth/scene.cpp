// Scene sampling and mesh building.
//
// Material coordinates (Tri::a) per material:
//   Ground            (x, z, 0) camera-frame ground position
//   CarBody, CarCabin car-local position (x forward, y down with 0 on the ground, z across)
//   CarWheel          position relative to the wheel centre, car-local axes
//   Facade, Roof      (u along the face, height above ground, face index 0..5), metres
//   Backdrop          (u along the skyline, height above ground, 0)
//   others            object-local position
#include "snvc/geometry/angles.hpp"
#include "scene.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>

#include "rng.hpp"

namespace snvc::synth {

using Eigen::Vector2d;
using Eigen::Vector3d;
using Eigen::Vector3f;

namespace {

constexpr double kPi = 3.14159265358979323846;

double round2(double v) { return std::round(v * 100.0) / 100.0; }

// Object pose: local -> camera frame, rotation `ry` about y (KITTI convention) then translation.
struct Pose {
  Vector3d t{0, 0, 0};
  double ry = 0;
  Vector3d dir(const Vector3d& d) const {
    const double c = std::cos(ry), s = std::sin(ry);
    return {c * d.x() + s * d.z(), d.y(), -s * d.x() + c * d.z()};
  }
  Vector3d apply(const Vector3d& p) const { return t + dir(p); }
};

using AttrFn = std::function<Vector3f(const Vector3d& local, const Vector3d& nlocal)>;

Vector3f local_attr(const Vector3d& p, const Vector3d&) { return p.cast<float>(); }

// Adds triangles of one object; polygons are convex and given in object-local coordinates.
class Builder {
 public:
  Builder(Scene& s, Kind kind) : s_(s) {
    Obj o;
    o.kind = kind;
    o.tri_begin = static_cast<int>(s.tris.size());
    o.hash = static_cast<uint32_t>(mix64(s.objs.size() * 7919u + 13u + s.tris.size()) & 0xffffffffu);
    s.objs.push_back(o);
    obj_ = static_cast<int>(s.objs.size()) - 1;
  }
  int obj() const { return obj_; }
  Obj& o() { return s_.objs[static_cast<size_t>(obj_)]; }

  void poly(const Pose& pose, const std::vector<Vector3d>& pts, const Vector3d& inside, Mat m,
            const AttrFn& attr) {
    if (pts.size() < 3) return;
    Vector3d n(0, 0, 0);
    for (size_t i = 1; i + 1 < pts.size() && n.norm() < 1e-12; ++i)
      n = (pts[i] - pts[0]).cross(pts[i + 1] - pts[0]);
    if (n.norm() < 1e-12) return;
    n.normalize();
    if (n.dot(pts[0] - inside) < 0) n = -n;
    const Vector3f nw = pose.dir(n).cast<float>();
    std::vector<Vector3f> wp(pts.size()), at(pts.size());
    for (size_t i = 0; i < pts.size(); ++i) {
      wp[i] = pose.apply(pts[i]).cast<float>();
      at[i] = attr(pts[i], n);
    }
    for (size_t i = 1; i + 1 < pts.size(); ++i) {
      Tri t;
      t.p[0] = wp[0], t.p[1] = wp[i], t.p[2] = wp[i + 1];
      t.a[0] = at[0], t.a[1] = at[i], t.a[2] = at[i + 1];
      t.n = nw;
      t.mat = m;
      t.obj = obj_;
      s_.tris.push_back(t);
    }
  }

  // Convex side profile (x, y) extruded across z with half width hw(y) = hw0 + hw_slope * y (planar sides).
  void profile_solid(const Pose& pose, const std::vector<Vector2d>& prof, double hw0, double hw_slope, Mat m,
                     const AttrFn& attr) {
    Vector2d c(0, 0);
    for (auto& p : prof) c += p;
    c /= static_cast<double>(prof.size());
    const Vector3d inside(c.x(), c.y(), 0);
    auto hw = [&](double y) { return hw0 + hw_slope * y; };
    std::vector<Vector3d> L, R;
    for (auto& p : prof) {
      L.emplace_back(p.x(), p.y(), -hw(p.y()));
      R.emplace_back(p.x(), p.y(), hw(p.y()));
    }
    poly(pose, L, inside, m, attr);
    poly(pose, R, inside, m, attr);
    for (size_t i = 0; i < prof.size(); ++i) {
      const size_t j = (i + 1) % prof.size();
      poly(pose, {L[i], L[j], R[j], R[i]}, inside, m, attr);
    }
  }

  // Frustum (cylinder when r0 == r1) from `base` along unit axis `ax`, length `len`, `seg` sides.
  void frustum(const Pose& pose, const Vector3d& base, const Vector3d& ax, double r0, double r1, double len,
               int seg, Mat m, const AttrFn& attr) {
    Vector3d e1 = std::fabs(ax.x()) < 0.9 ? ax.cross(Vector3d::UnitX()).normalized()
                                          : ax.cross(Vector3d::UnitY()).normalized();
    Vector3d e2 = ax.cross(e1);
    const Vector3d top = base + ax * len;
    const Vector3d inside = base + ax * (len * 0.5);
    std::vector<Vector3d> B, T;
    for (int i = 0; i < seg; ++i) {
      const double a = 2 * kPi * i / seg;
      const Vector3d d = e1 * std::cos(a) + e2 * std::sin(a);
      B.push_back(base + d * r0);
      T.push_back(top + d * r1);
    }
    poly(pose, B, inside, m, attr);
    if (r1 > 1e-4) poly(pose, T, inside, m, attr);
    for (int i = 0; i < seg; ++i) {
      const int j = (i + 1) % seg;
      if (r1 > 1e-4)
        poly(pose, {B[i], B[j], T[j], T[i]}, inside, m, attr);
      else
        poly(pose, {B[i], B[j], top}, inside, m, attr);
    }
  }

  // Axis-aligned box in local coordinates.
  void box(const Pose& pose, const Vector3d& lo, const Vector3d& hi, Mat m, const AttrFn& attr) {
    const Vector3d inside = (lo + hi) * 0.5;
    auto P = [&](int i) {
      return Vector3d(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z());
    };
    const int faces[6][4] = {{0, 2, 6, 4}, {1, 3, 7, 5}, {0, 1, 5, 4},
                             {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 5, 7, 6}};
    for (auto& f : faces) poly(pose, {P(f[0]), P(f[1]), P(f[2]), P(f[3])}, inside, m, attr);
  }

  // Icosphere (one subdivision, 80 faces) with radii (rx, ry, rz) and radial jitter.
  void blob(const Pose& pose, const Vector3d& c, const Vector3d& r, double jitter, Rng& rng, Mat m,
            const AttrFn& attr) {
    const double t = (1 + std::sqrt(5.0)) / 2;
    std::vector<Vector3d> v = {{-1, t, 0},  {1, t, 0},  {-1, -t, 0}, {1, -t, 0}, {0, -1, t},  {0, 1, t},
                               {0, -1, -t}, {0, 1, -t}, {t, 0, -1},  {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
    std::vector<std::array<int, 3>> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                         {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                         {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                         {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
    for (auto& x : v) x.normalize();
    std::vector<std::array<int, 3>> g;
    for (auto& tri : f) {
      int mid[3];
      for (int k = 0; k < 3; ++k) {
        v.push_back((v[static_cast<size_t>(tri[k])] + v[static_cast<size_t>(tri[(k + 1) % 3])]).normalized());
        mid[k] = static_cast<int>(v.size()) - 1;
      }
      g.push_back({tri[0], mid[0], mid[2]});
      g.push_back({tri[1], mid[1], mid[0]});
      g.push_back({tri[2], mid[2], mid[1]});
      g.push_back({mid[0], mid[1], mid[2]});
    }
    // Same jitter for a shared vertex position (duplicates from subdivision): key by rounded position.
    auto jit = [&](const Vector3d& d) {
      const uint64_t k = static_cast<uint64_t>(std::llround(d.x() * 1000) * 73856093) ^
                         static_cast<uint64_t>(std::llround(d.y() * 1000) * 19349663) ^
                         static_cast<uint64_t>(std::llround(d.z() * 1000) * 83492791);
      return 1.0 + jitter * (2.0 * hash01(k, rng_salt_) - 1.0);
    };
    rng_salt_ = rng.next();
    for (auto& tri : g) {
      std::vector<Vector3d> pts;
      for (int k = 0; k < 3; ++k) {
        const Vector3d& d = v[static_cast<size_t>(tri[k])];
        pts.push_back(c + d.cwiseProduct(r) * jit(d));
      }
      poly(pose, pts, c, m, attr);
    }
  }

  void finish() {
    Obj& ob = o();
    ob.tri_end = static_cast<int>(s_.tris.size());
    ob.lo = Vector3f::Constant(1e30f);
    ob.hi = Vector3f::Constant(-1e30f);
    for (int i = ob.tri_begin; i < ob.tri_end; ++i)
      for (auto& p : s_.tris[static_cast<size_t>(i)].p) {
        ob.lo = ob.lo.cwiseMin(p);
        ob.hi = ob.hi.cwiseMax(p);
      }
  }

 private:
  Scene& s_;
  int obj_ = -1;
  uint64_t rng_salt_ = 0;
};

// Ground footprint for collision tests: oriented rectangle (or circle when hw == 0 and r > 0).
struct Footprint {
  double cx, cz, hl, hw, ry;
};

bool overlap(const Footprint& a, const Footprint& b, double margin) {
  // Separating axis test of two oriented rectangles in (x, z).
  const Vector2d ca(a.cx, a.cz), cb(b.cx, b.cz);
  const Vector2d ua(std::cos(a.ry), -std::sin(a.ry)), wa(std::sin(a.ry), std::cos(a.ry));
  const Vector2d ub(std::cos(b.ry), -std::sin(b.ry)), wb(std::sin(b.ry), std::cos(b.ry));
  const double ahl = a.hl + margin / 2, ahw = a.hw + margin / 2, bhl = b.hl + margin / 2,
               bhw = b.hw + margin / 2;
  const Vector2d d = cb - ca;
  for (const Vector2d& ax : {ua, wa, ub, wb}) {
    const double ra = ahl * std::fabs(ua.dot(ax)) + ahw * std::fabs(wa.dot(ax));
    const double rb = bhl * std::fabs(ub.dot(ax)) + bhw * std::fabs(wb.dot(ax));
    if (std::fabs(d.dot(ax)) > ra + rb) return false;
  }
  return true;
}

Vector3f rgb(double r, double g, double b) {
  return Vector3f(static_cast<float>(r), static_cast<float>(g), static_cast<float>(b));
}

Vector3f car_paint(Rng& r) {
  static const float pal[][3] = {{0.80f, 0.80f, 0.80f}, {0.55f, 0.56f, 0.58f}, {0.30f, 0.31f, 0.33f},
                                 {0.05f, 0.05f, 0.06f}, {0.08f, 0.12f, 0.30f}, {0.50f, 0.05f, 0.05f},
                                 {0.60f, 0.55f, 0.42f}, {0.10f, 0.25f, 0.12f}, {0.70f, 0.70f, 0.72f},
                                 {0.20f, 0.30f, 0.55f}, {0.75f, 0.45f, 0.10f}, {0.35f, 0.12f, 0.20f}};
  const int i = r.integer(0, 11);
  const float v = static_cast<float>(r.uniform(0.85, 1.12));
  return Vector3f(pal[i][0], pal[i][1], pal[i][2]) * v;
}

class SceneSampler {
 public:
  SceneSampler(uint64_t seed, int frame)
      : rng_(mix64(seed) ^ mix64(static_cast<uint64_t>(frame) + 0x1234567ull)) {}
  // Sequence mode: a different random stream per sequence, and everything `reach` metres further along the road.
  SceneSampler(uint64_t seed, int sequence, double reach)
      : rng_(mix64(seed ^ 0x5e9e9ce5ull) ^ mix64(static_cast<uint64_t>(sequence) + 0x7654321ull)),
        seq_(true),
        reach_(reach) {}

  World run_world() {
    World w;
    w.scene = run();
    w.motion = motion_;
    w.ego_u = ego_u_;
    w.lane_w = w.scene.road.lane_w;
    const double k = rng_.uniform();
    w.ego_speed = k < 0.1 ? 0.0 : rng_.uniform(5.0, 14.0);
    return w;
  }

  Scene run() {
    s_.calib = kitti_calibration();
    s_.ground_y = round2(rng_.normal_clipped(1.65, 0.04, 2.5));
    sample_light();
    sample_road();
    add_ground();
    add_backdrop();
    add_buildings();
    add_trees();
    add_distractors();
    if (seq_)
      add_cars_sequence();
    else
      add_cars();
    return std::move(s_);
  }

 private:
  Rng rng_;
  Scene s_;
  std::vector<Footprint> obstacles_;  // static things cars must not intersect
  std::vector<Footprint> cars_fp_;
  bool seq_ = false;       // sequence mode (sample_world); false: a single frame, as sample_scene always drew it
  double reach_ = 0;       // sequence mode: metres beyond a single frame's range
  std::vector<CarMotion> motion_;
  double ego_u_ = 0;

  // Road coordinates -> camera frame ground position.
  Vector2d world(double u, double v) const {
    const double c = std::cos(s_.road.yaw), s = std::sin(s_.road.yaw);
    return {s_.road.x0 + u * c + v * s, -u * s + v * c};
  }
  double road_ry() const { return s_.road.yaw - kPi / 2; }  // KITTI ry of something heading along the road

  void sample_light() {
    Light& L = s_.light;
    const double el = rng_.uniform(0.30, 1.15), az = rng_.uniform(0, 2 * kPi);
    L.sun_dir =
        Vector3d(std::cos(el) * std::sin(az), -std::sin(el), std::cos(el) * std::cos(az)).cast<float>();
    L.clouds = static_cast<float>(rng_.uniform(0, 1));
    const double warm = rng_.uniform(-0.05, 0.1);
    const double is = (1.0 - 0.7 * L.clouds) * rng_.uniform(0.85, 1.25);
    L.sun = rgb(1.0 + warm, 0.96, 0.9 - warm) * static_cast<float>(is);
    const double ia = rng_.uniform(0.32, 0.45) * (1.0 + 0.6 * L.clouds);
    L.ambient = rgb(0.92, 0.97, 1.08) * static_cast<float>(ia);
    const float grey = L.clouds;
    L.sky_zenith = rgb(0.25, 0.42, 0.78) * (1 - grey) + rgb(0.62, 0.64, 0.68) * grey;
    L.sky_horizon = rgb(0.72, 0.80, 0.88) * (1 - grey) + rgb(0.80, 0.81, 0.83) * grey;
    L.haze = static_cast<float>(rng_.uniform(1500, 5000));
    L.exposure = static_cast<float>(rng_.uniform(0.8, 1.15));
  }

  void sample_road() {
    Road& r = s_.road;
    r.yaw = rng_.normal_clipped(0, 0.05, 3);
    const double pl = rng_.uniform();
    r.lanes = pl < 0.15 ? 1 : pl < 0.65 ? 2 : pl < 0.85 ? 3 : 4;
    r.lane_w = rng_.uniform(3.0, 3.75);
    r.two_way = r.lanes == 1 || rng_.chance(0.75);
    r.half_drive = r.lanes * r.lane_w / 2;
    for (double& p : r.park_w) p = rng_.chance(0.5) ? rng_.uniform(2.0, 2.5) : 0.0;
    r.sidewalk_w = rng_.uniform(1.5, 4.0);
    // Ego lane: a same-direction lane (right half on two-way roads).
    const int first_same = (r.two_way && r.lanes > 1) ? r.lanes / 2 : 0;
    const int lane = rng_.integer(first_same, r.lanes - 1);
    const double u_cam = -r.half_drive + (lane + 0.5) * r.lane_w + rng_.normal_clipped(0, 0.2, 2);
    r.x0 = -u_cam / std::cos(r.yaw);
    ego_u_ = u_cam;
    r.cross = rng_.chance(0.3);
    r.cross_v = rng_.uniform(18, 45);
    r.cross_w = rng_.uniform(7, 11);
    r.zebra = rng_.chance(0.5);
    const double a = rng_.uniform(0.13, 0.28), tint = rng_.uniform(-0.01, 0.015);
    r.asphalt = rgb(a + tint, a + tint * 0.5, a);
    const double w = rng_.uniform(0.30, 0.52);
    r.walk = rgb(w * rng_.uniform(0.95, 1.08), w, w * rng_.uniform(0.9, 1.02));
    r.verge_grass = rng_.chance(0.6);
    r.verge = r.verge_grass ? rgb(rng_.uniform(0.12, 0.22), rng_.uniform(0.2, 0.32), rng_.uniform(0.06, 0.12))
                            : rgb(rng_.uniform(0.26, 0.34), rng_.uniform(0.25, 0.31),
                                  rng_.uniform(0.22, 0.27));  // dirt / gravel
  }

  bool in_cross(double v, double margin) const {
    return s_.road.cross && std::fabs(v - s_.road.cross_v) < s_.road.cross_w / 2 + margin;
  }

  void add_ground() {
    Builder b(s_, Kind::Ground);
    const double y = s_.ground_y, step = 20.0;
    const Pose id;
    for (double x = -200; x < 200; x += step)
      for (double z = -20; z < 400; z += step) {
        const double x1 = x + step, z1 = z + step;
        b.poly(id, {{x, y, z}, {x1, y, z}, {x1, y, z1}, {x, y, z1}}, Vector3d(x, y + 1, z), Mat::Ground,
               [](const Vector3d& p, const Vector3d&) {
                 return Vector3f(static_cast<float>(p.x()), static_cast<float>(p.z()), 0.f);
               });
      }
    b.finish();
  }

  // A far skyline (hills / tree line / city) as a strip of vertical quads facing the camera.
  void add_backdrop() {
    Builder b(s_, Kind::Backdrop);
    b.o().col = rng_.chance(0.5) ? rgb(0.18, 0.24, 0.16) : rgb(0.35, 0.36, 0.38);
    const double y = s_.ground_y;
    const double dist = rng_.uniform(170, 300) + reach_;
    double hgt = rng_.uniform(5, 30);
    const Pose id;
    for (double u = -420; u < 420; u += 20) {
      const double h1 = std::clamp(hgt + rng_.normal(0, 6), 3.0, 45.0);
      const double d0 = dist + 15 * std::sin(u * 0.01), d1 = dist + 15 * std::sin((u + 20) * 0.01);
      const Vector2d p0 = world(u, d0), p1 = world(u + 20, d1);
      const double ua = u, ub = u + 20;
      const Vector3d A(p0.x(), y, p0.y()), B(p1.x(), y, p1.y()), C(p1.x(), y - h1, p1.y()),
          D(p0.x(), y - hgt, p0.y());
      // The "inside" lies beyond the strip, so the normal faces the camera.
      const Vector3d far = (A + B) * 0.5 + Vector3d(std::sin(s_.road.yaw), 0, std::cos(s_.road.yaw)) * 10.0;
      b.poly(Pose(), {A, B, C, D}, far, Mat::Backdrop, [&](const Vector3d& p, const Vector3d&) {
        const double t = (p - A).norm() / std::max(1e-9, (B - A).norm());
        return Vector3f(static_cast<float>(ua + (ub - ua) * std::clamp(t, 0.0, 1.0)),
                        static_cast<float>(y - p.y()), 0.f);
      });
      hgt = h1;
    }
    b.finish();
  }

  void add_buildings() {
    const Road& r = s_.road;
    for (int side = 0; side < 2; ++side) {
      if (!rng_.chance(0.75)) continue;
      const double sgn = side == 0 ? 1.0 : -1.0;
      const double base_setback = r.half_total(side) + r.sidewalk_w +
                                  (rng_.chance(0.5) ? rng_.uniform(0.0, 1.0) : rng_.uniform(2, 9));
      double v = rng_.uniform(-15, 0);
      const int style_bias = rng_.integer(0, 3);
      while (v < 170 + reach_) {
        const double len = rng_.uniform(8, 26);
        if (in_cross(v + len / 2, len / 2 + 2)) {
          v += len;
          continue;
        }
        const double depth = rng_.uniform(8, 16), height = rng_.uniform(5, 24);
        const double setback = base_setback + (rng_.chance(0.3) ? rng_.uniform(0, 4) : 0.0);
        const double uc = sgn * (setback + depth / 2), vc = v + len / 2;
        add_building(uc, vc, len, depth, height, rng_.chance(0.6) ? style_bias : rng_.integer(0, 3));
        v += len + (rng_.chance(0.5) ? 0.0 : rng_.uniform(1, 8));
      }
    }
    // Buildings across the far end of the road, beyond any car.
    if (rng_.chance(0.5)) {
      for (double u = -60; u < 60;) {
        const double len = rng_.uniform(10, 30);
        add_building(u + len / 2, rng_.uniform(100, 150) + reach_, len, 12, rng_.uniform(8, 30), rng_.integer(0, 3));
        u += len + rng_.uniform(0, 10);
      }
    }
  }

  void add_building(double uc, double vc, double len, double depth, double height, int style) {
    Builder b(s_, Kind::Building);
    Obj& o = b.o();
    static const float walls[][3] = {{0.62f, 0.58f, 0.50f}, {0.75f, 0.73f, 0.68f}, {0.45f, 0.45f, 0.47f},
                                     {0.55f, 0.30f, 0.22f}, {0.70f, 0.62f, 0.42f}, {0.50f, 0.55f, 0.55f},
                                     {0.66f, 0.50f, 0.40f}, {0.35f, 0.33f, 0.30f}};
    const int wi = rng_.integer(0, 7);
    o.col = Vector3f(walls[wi][0], walls[wi][1], walls[wi][2]) * static_cast<float>(rng_.uniform(0.85, 1.1));
    o.col2 = rgb(0.25, 0.25, 0.27) * static_cast<float>(rng_.uniform(0.7, 1.3));
    o.p[0] = static_cast<float>(rng_.uniform(2.8, 3.6));  // floor height
    o.p[1] = static_cast<float>(rng_.uniform(0.8, 1.8));  // window width
    o.p[2] = static_cast<float>(rng_.uniform(2.2, 4.0));  // window spacing
    o.p[3] = static_cast<float>(rng_.uniform(1.1, 1.8));  // window height
    o.p[4] = static_cast<float>(style);                   // 0 plaster, 1 brick, 2 office glass, 3 panels
    o.p[5] = rng_.chance(0.4) ? 1.f : 0.f;                // shop front on the ground floor
    if (o.p[2] < o.p[1] + 0.6f) o.p[2] = o.p[1] + 0.6f;
    const Vector2d c = world(uc, vc);
    Pose pose;
    pose.t = Vector3d(c.x(), s_.ground_y, c.y());
    pose.ry = road_ry();
    const double hl = len / 2, hd = depth / 2;
    b.box(pose, Vector3d(-hl, -height, -hd), Vector3d(hl, 0, hd), Mat::Facade,
          [=](const Vector3d& p, const Vector3d& n) {
            int face = 0;
            float u = 0;
            if (std::fabs(n.x()) > 0.5) {
              face = n.x() > 0 ? 0 : 1;
              u = static_cast<float>(p.z() + hd);
            } else if (std::fabs(n.z()) > 0.5) {
              face = n.z() > 0 ? 2 : 3;
              u = static_cast<float>(p.x() + hl);
            } else {
              face = n.y() < 0 ? 4 : 5;
              return Vector3f(static_cast<float>(p.x()), static_cast<float>(p.z()), static_cast<float>(face));
            }
            return Vector3f(u, static_cast<float>(-p.y()), static_cast<float>(face));
          });
    // Roof: retag the top face triangles.
    for (int i = o.tri_begin; i < static_cast<int>(s_.tris.size()); ++i)
      if (s_.tris[static_cast<size_t>(i)].a[0].z() == 4.f) s_.tris[static_cast<size_t>(i)].mat = Mat::Roof;
    b.finish();
    obstacles_.push_back({c.x(), c.y(), hl, hd, pose.ry});
    Caster k;
    k.c = pose.t + Vector3d(0, -height / 2, 0);
    k.half = Vector3d(hl, height / 2, hd);
    k.ry = pose.ry;
    add_caster(k, std::hypot(hl, hd), height);
  }

  void add_caster(Caster k, double radius, double top) {
    const Vector3f& L = s_.light.sun_dir;
    const double t = top / std::max(0.2, static_cast<double>(-L.y()));
    const double sx = -L.x() * t, sz = -L.z() * t;
    k.lo_x = k.c.x() - radius + std::min(0.0, sx);
    k.hi_x = k.c.x() + radius + std::max(0.0, sx);
    k.lo_z = k.c.z() - radius + std::min(0.0, sz);
    k.hi_z = k.c.z() + radius + std::max(0.0, sz);
    s_.casters.push_back(k);
  }

  void add_trees() {
    const Road& r = s_.road;
    for (int side = 0; side < 2; ++side) {
      if (!rng_.chance(0.55)) continue;
      const double sgn = side == 0 ? 1.0 : -1.0;
      const double u = sgn * (r.half_total(side) + r.sidewalk_w * rng_.uniform(0.55, 0.85));
      for (double v = rng_.uniform(0, 10); v < 110 + reach_; v += rng_.uniform(7, 16)) {
        if (in_cross(v, 1.5)) continue;
        add_tree(u, v);
      }
    }
  }

  void add_tree(double u, double v) {
    const Vector2d c = world(u, v);
    const double trunk_h = rng_.uniform(1.8, 3.5), tr = rng_.uniform(0.1, 0.22);
    const double cr = rng_.uniform(1.2, 3.0);
    Builder b(s_, Kind::Tree);
    Obj& o = b.o();
    o.col = rgb(rng_.uniform(0.08, 0.2), rng_.uniform(0.18, 0.32), rng_.uniform(0.05, 0.12));
    o.col2 = rgb(0.28, 0.22, 0.16) * static_cast<float>(rng_.uniform(0.7, 1.2));
    Pose pose;
    pose.t = Vector3d(c.x(), s_.ground_y, c.y());
    pose.ry = rng_.uniform(0, 2 * kPi);
    b.frustum(pose, Vector3d(0, 0, 0), Vector3d(0, -1, 0), tr, tr * 0.7, trunk_h + cr * 0.5, 7, Mat::Bark,
              local_attr);
    const Vector3d cc(0, -(trunk_h + cr * 0.9), 0);
    b.blob(pose, cc, Vector3d(cr, cr * rng_.uniform(0.8, 1.2), cr), 0.18, rng_, Mat::Foliage, local_attr);
    b.finish();
    obstacles_.push_back({c.x(), c.y(), tr + 0.2, tr + 0.2, 0});
    Caster k;
    k.sphere = true;
    k.c = pose.t + cc;
    k.half = Vector3d(cr * 0.9, 0, 0);
    add_caster(k, cr, trunk_h + 2 * cr);
  }

  void add_distractors() {
    const Road& r = s_.road;
    const int n = static_cast<int>(std::lround(rng_.integer(3, 12) * (1.0 + reach_ / 72.0)));
    for (int i = 0; i < n; ++i) {
      const int side = rng_.integer(0, 1);
      const double sgn = side == 0 ? 1.0 : -1.0;
      const int type = rng_.integer(0, 6);  // 0 lamp, 1 sign, 2 bollard, 3 bin, 4 cone, 5 barrier, 6 crate
      double u = sgn * (r.half_total(side) + rng_.uniform(0.3, std::max(0.4, r.sidewalk_w - 0.3)));
      if ((type == 4 || type == 5) && rng_.chance(0.6))
        u = sgn * (r.half_total(side) - rng_.uniform(0.4, 1.2));
      const double v = rng_.uniform(3, 75 + reach_);
      const Vector2d c = world(u, v);
      Footprint fp{c.x(), c.y(), 0.35, 0.35, road_ry()};
      if (type == 5) fp.hl = 1.3;
      bool clash = false;
      for (auto& o : obstacles_) clash = clash || overlap(fp, o, 0.2);
      if (clash) continue;
      add_distractor(type, c, fp);
      obstacles_.push_back(fp);
    }
  }

  void add_distractor(int type, const Vector2d& c, const Footprint& fp) {
    Builder b(s_, Kind::Distractor);
    Obj& o = b.o();
    Pose pose;
    pose.t = Vector3d(c.x(), s_.ground_y, c.y());
    pose.ry = fp.ry;
    const Vector3d up(0, -1, 0);
    o.p[0] = static_cast<float>(type);
    switch (type) {
      case 0: {  // street lamp: pole, arm, head
        const double h = rng_.uniform(4.5, 8);
        o.col = rgb(0.35, 0.37, 0.38);
        b.frustum(pose, Vector3d(0, 0, 0), up, 0.09, 0.06, h, 8, Mat::Metal, local_attr);
        const double side = (c.x() > 0 ? -1.0 : 1.0);
        b.box(pose, Vector3d(-0.05, -h - 0.08, std::min(0.0, side * 1.4)),
              Vector3d(0.05, -h + 0.02, std::max(0.0, side * 1.4)), Mat::Metal, local_attr);
        b.box(pose, Vector3d(-0.15, -h - 0.12, side * 1.4 - 0.3), Vector3d(0.15, -h + 0.05, side * 1.4 + 0.3),
              Mat::Plastic, local_attr);
        break;
      }
      case 1: {  // traffic sign: pole and plate facing the road
        const double h = rng_.uniform(2.0, 2.8);
        o.col = rgb(0.4, 0.4, 0.42);
        o.col2 = rng_.chance(0.5) ? rgb(0.05, 0.15, 0.5) : rgb(0.6, 0.05, 0.05);
        b.frustum(pose, Vector3d(0, 0, 0), up, 0.04, 0.04, h, 6, Mat::Metal, local_attr);
        const double s = rng_.uniform(0.25, 0.4);
        b.box(pose, Vector3d(-0.03, -h - s, -s), Vector3d(0.03, -h + s, s), Mat::Sign, local_attr);
        break;
      }
      case 2:  // bollard
        o.col = rgb(0.55, 0.55, 0.5);
        o.col2 = rgb(0.7, 0.1, 0.05);
        b.frustum(pose, Vector3d(0, 0, 0), up, 0.1, 0.09, rng_.uniform(0.7, 1.1), 8, Mat::Plastic,
                  local_attr);
        break;
      case 3: {  // wheelie bin
        o.col = rng_.chance(0.5) ? rgb(0.1, 0.3, 0.12) : rgb(0.2, 0.2, 0.22);
        o.col2 = o.col * 0.6f;
        b.box(pose, Vector3d(-0.3, -1.05, -0.3), Vector3d(0.3, 0, 0.3), Mat::Plastic, local_attr);
        b.box(pose, Vector3d(-0.33, -1.12, -0.33), Vector3d(0.33, -1.05, 0.33), Mat::Plastic, local_attr);
        break;
      }
      case 4:  // traffic cone
        o.col = rgb(0.85, 0.3, 0.03);
        o.col2 = rgb(0.9, 0.9, 0.9);
        b.frustum(pose, Vector3d(0, 0, 0), up, 0.17, 0.03, rng_.uniform(0.5, 0.8), 10, Mat::Plastic,
                  local_attr);
        o.p[1] = 1;  // striped
        break;
      case 5: {  // construction barrier
        o.col = rgb(0.8, 0.05, 0.05);
        o.col2 = rgb(0.9, 0.9, 0.9);
        o.p[1] = 2;  // diagonal stripes
        b.box(pose, Vector3d(-1.2, -1.0, -0.12), Vector3d(1.2, -0.6, 0.12), Mat::Plastic, local_attr);
        b.box(pose, Vector3d(-1.1, -0.6, -0.05), Vector3d(-1.0, 0, 0.05), Mat::Metal, local_attr);
        b.box(pose, Vector3d(1.0, -0.6, -0.05), Vector3d(1.1, 0, 0.05), Mat::Metal, local_attr);
        break;
      }
      default: {  // crate / electrical box
        const double s = rng_.uniform(0.4, 0.9);
        o.col = rng_.chance(0.5) ? rgb(0.45, 0.35, 0.2) : rgb(0.5, 0.52, 0.5);
        o.col2 = o.col * 0.5f;
        b.box(pose, Vector3d(-s / 2, -rng_.uniform(0.6, 1.4), -s / 2), Vector3d(s / 2, 0, s / 2),
              Mat::Plastic, local_attr);
        break;
      }
    }
    b.finish();
    s_.distractors.push_back(b.obj());
    if (type == 3 || type == 5 || type == 6) {
      Caster k;
      k.c = pose.t + Vector3d(0, -0.5, 0);
      k.half = Vector3d(fp.hl * 0.8, 0.5, 0.3);
      k.ry = pose.ry;
      add_caster(k, fp.hl + 0.3, 1.2);
    }
  }

  // Distance along the road: KITTI's cars are denser near the ego car than far away.
  double sample_v() { return rng_.chance(0.35) ? rng_.uniform(3, 16) : rng_.uniform(5, 72); }

  void add_cars() {
    const Road& r = s_.road;
    int target = 0;
    if (!rng_.chance(0.04))
      target = static_cast<int>(std::lround(std::clamp(rng_.normal(6.5, 3.5), 1.0, 15.0)));
    const int lanes_opp = (r.two_way && r.lanes > 1) ? r.lanes / 2 : 0;
    for (int attempt = 0; attempt < target * 30 && static_cast<int>(s_.cars.size()) < target; ++attempt) {
      double u = 0, v = 0, rel = 0;  // rel: heading relative to the road direction
      const double cat = rng_.uniform();
      if (cat < 0.45) {  // driving in a lane
        const int lane = rng_.integer(0, r.lanes - 1);
        u = -r.half_drive + (lane + 0.5) * r.lane_w + rng_.normal_clipped(0, 0.25, 2);
        v = sample_v();
        rel = (lane < lanes_opp ? kPi : 0.0) + rng_.normal_clipped(0, 0.03, 3);
      } else if (cat < 0.82) {  // parked at the kerb
        const int side = rng_.integer(0, 1);
        const double sgn = side == 0 ? 1.0 : -1.0;
        u = r.park_w[side] > 0 ? sgn * (r.half_drive + r.park_w[side] / 2) : sgn * (r.half_drive - 1.0);
        u += rng_.normal_clipped(0, 0.12, 2);
        v = sample_v();
        const bool oncoming_side = side == 1 && r.two_way && r.lanes > 1;
        rel = (oncoming_side != rng_.chance(0.15) ? kPi : 0.0) + rng_.normal_clipped(0, 0.05, 3);
      } else if (cat < 0.92 && r.cross) {  // crossing at the intersection
        v = r.cross_v + (rng_.chance(0.5) ? 1 : -1) * rng_.uniform(1.2, 2.2);
        u = rng_.uniform(-25, 25);
        rel = (v > r.cross_v ? -kPi / 2 : kPi / 2) + rng_.normal_clipped(0, 0.05, 3);
      } else {  // parked off the road (lot, driveway), any orientation
        const int side = rng_.integer(0, 1);
        const double sgn = side == 0 ? 1.0 : -1.0;
        u = sgn * (r.half_total(side) + r.sidewalk_w + rng_.uniform(1.5, 7));
        v = rng_.uniform(3, 60);
        const double k = rng_.uniform();
        rel = k < 0.4 ? kPi / 2 : k < 0.8 ? -kPi / 2 : rng_.uniform(-kPi, kPi);
        rel += rng_.normal_clipped(0, 0.08, 3);
      }
      try_car(u, v, rel);
    }
  }

  // Sequence mode: cars over the whole reach (lane cars also up to 30 m behind the camera, so that some overtake
  // the ego car), each with its motion. Lane cars drive their lane at their own speed; parked cars stand in the
  // parking strips only (on a road without strips a parked car would block a lane for good); cars at a crossing
  // wait beside the main road, off its lanes.
  void add_cars_sequence() {
    const Road& r = s_.road;
    const double far = 72.0 + reach_, span = far + 30.0;
    const int target =
        static_cast<int>(std::lround(std::clamp(rng_.normal(6.5, 3.5), 1.0, 15.0) * span / 72.0));
    const int lanes_opp = (r.two_way && r.lanes > 1) ? r.lanes / 2 : 0;
    for (int attempt = 0; attempt < target * 30 && static_cast<int>(s_.cars.size()) < target; ++attempt) {
      CarMotion m;
      double rel = 0;
      const double cat = rng_.uniform();
      if (cat < 0.55) {  // driving in a lane
        const int lane = rng_.integer(0, r.lanes - 1);
        m.u = -r.half_drive + (lane + 0.5) * r.lane_w + rng_.normal_clipped(0, 0.15, 2);
        m.v0 = rng_.uniform(-30, far);
        m.dir = lane < lanes_opp ? -1 : 1;
        m.speed = rng_.uniform(6.0, 15.0);
        rel = (m.dir < 0 ? kPi : 0.0) + rng_.normal_clipped(0, 0.02, 3);
      } else if (cat < 0.85) {  // parked in a parking strip
        const int side = rng_.integer(0, 1);
        if (r.park_w[side] <= 0) continue;
        const double sgn = side == 0 ? 1.0 : -1.0;
        m.u = sgn * (r.half_drive + r.park_w[side] / 2) + rng_.normal_clipped(0, 0.12, 2);
        m.v0 = rng_.uniform(-10, far);
        const bool oncoming_side = side == 1 && r.two_way && r.lanes > 1;
        rel = (oncoming_side != rng_.chance(0.15) ? kPi : 0.0) + rng_.normal_clipped(0, 0.05, 3);
      } else if (cat < 0.92 && r.cross) {  // waiting at the crossing, beside the main road
        const int side = rng_.integer(0, 1);
        const double sgn = side == 0 ? 1.0 : -1.0;
        m.v0 = r.cross_v + (rng_.chance(0.5) ? 1 : -1) * rng_.uniform(1.2, 2.2);
        m.u = sgn * (r.half_total(side) + r.sidewalk_w + rng_.uniform(2.5, 20));
        rel = (m.v0 > r.cross_v ? -kPi / 2 : kPi / 2) + rng_.normal_clipped(0, 0.05, 3);
      } else {  // parked off the road, any orientation
        const int side = rng_.integer(0, 1);
        const double sgn = side == 0 ? 1.0 : -1.0;
        m.u = sgn * (r.half_total(side) + r.sidewalk_w + rng_.uniform(1.5, 7));
        m.v0 = rng_.uniform(-10, 60 + reach_);
        const double k = rng_.uniform();
        rel = k < 0.4 ? kPi / 2 : k < 0.8 ? -kPi / 2 : rng_.uniform(-kPi, kPi);
        rel += rng_.normal_clipped(0, 0.08, 3);
      }
      const size_t before = s_.cars.size();
      try_car(m.u, m.v0, rel);
      if (s_.cars.size() > before) motion_.push_back(m);
    }
  }

  void try_car(double u, double v, double rel) {
    const Vector2d c = world(u, v);
    Car car;
    car.h = round2(rng_.normal_clipped(1.53, 0.14, 2.5));
    car.w = round2(rng_.normal_clipped(1.63, 0.10, 2.5));
    car.l = round2(rng_.normal_clipped(3.88, 0.43, 2.5));
    car.x = round2(c.x());
    car.y = s_.ground_y;
    car.z = round2(c.y());
    car.ry = round2(geometry::wrap_pi(road_ry() + rel));
    if (car.ry > kPi || car.ry < -kPi) car.ry = round2(geometry::wrap_pi(car.ry));
    if (!seq_) {
      if (car.z < 3.0 || car.z > 70.0) return;
      // Roughly in view (label-less cars far outside the image only cost time).
      if (std::fabs(car.x) > car.z * 0.95 + 4.0) return;
    }
    // Not inside the ego car (which extends about 2.5 m ahead of the camera).
    const Footprint ego{0, 0.0, 2.8, 1.1, -kPi / 2};
    const Footprint fp{car.x, car.z, car.l / 2, car.w / 2, car.ry};
    if (overlap(fp, ego, 0.4)) return;
    for (auto& o : cars_fp_)
      if (overlap(fp, o, 0.35)) return;
    for (auto& o : obstacles_)
      if (overlap(fp, o, 0.2)) return;
    cars_fp_.push_back(fp);
    build_car(car);
  }

  void build_car(Car car) {
    // Shape from the sampled size so that the size statistics stay KITTI's.
    if (car.h > 1.66)
      car.shape = rng_.chance(0.7) ? 3 : 4;
    else if (car.l < 3.65)
      car.shape = 1;
    else
      car.shape = rng_.chance(0.65) ? 0 : (rng_.chance(0.5) ? 2 : 1);
    const double l = car.l, h = car.h, w = car.w, L = l / 2;
    const double sc = l / 3.88;
    car.clearance = car.shape >= 3 ? rng_.uniform(0.19, 0.25) : rng_.uniform(0.13, 0.2);
    car.wheel_r = std::clamp(car.shape >= 3 ? rng_.uniform(0.34, 0.38) : rng_.uniform(0.29, 0.33),
                             car.clearance * 0.7, h * 0.3);
    double cab_frac = car.shape == 4   ? rng_.uniform(0.42, 0.5)
                      : car.shape == 3 ? rng_.uniform(0.33, 0.38)
                                       : rng_.uniform(0.34, 0.40);
    const double ch = h * cab_frac;
    car.body_h = h - ch;
    car.axle_f = L - rng_.uniform(0.72, 0.92) * sc;
    car.axle_r = -L + rng_.uniform(0.68, 0.95) * sc;
    switch (car.shape) {
      case 0:  // sedan
        car.cab_fb = rng_.uniform(0.2, 0.26) * l;
        car.cab_ft = car.cab_fb - rng_.uniform(1.0, 1.3) * ch;
        car.cab_rb = -rng_.uniform(0.32, 0.38) * l;
        car.cab_rt = car.cab_rb + rng_.uniform(0.7, 1.0) * ch;
        break;
      case 1:  // hatchback
        car.cab_fb = rng_.uniform(0.2, 0.26) * l;
        car.cab_ft = car.cab_fb - rng_.uniform(1.0, 1.3) * ch;
        car.cab_rb = -L + rng_.uniform(0.12, 0.22);
        car.cab_rt = car.cab_rb + rng_.uniform(0.2, 0.45) * ch;
        break;
      case 2:  // wagon
        car.cab_fb = rng_.uniform(0.2, 0.25) * l;
        car.cab_ft = car.cab_fb - rng_.uniform(1.0, 1.3) * ch;
        car.cab_rb = -L + rng_.uniform(0.1, 0.18);
        car.cab_rt = car.cab_rb + rng_.uniform(0.05, 0.15) * ch;
        break;
      case 3:  // SUV
        car.cab_fb = rng_.uniform(0.22, 0.28) * l;
        car.cab_ft = car.cab_fb - rng_.uniform(0.8, 1.0) * ch;
        car.cab_rb = -L + rng_.uniform(0.08, 0.15);
        car.cab_rt = car.cab_rb + rng_.uniform(0.05, 0.15) * ch;
        break;
      default:  // van-like
        car.cab_fb = L - rng_.uniform(0.45, 0.7);
        car.cab_ft = car.cab_fb - rng_.uniform(0.5, 0.7) * ch;
        car.cab_rb = -L + 0.06;
        car.cab_rt = car.cab_rb + 0.04;
        break;
    }
    car.cab_hw_b = w / 2 - 0.06;
    car.cab_hw_t = w / 2 - rng_.uniform(0.14, 0.24);

    Builder b(s_, Kind::Car);
    Obj& o = b.o();
    o.car = static_cast<int>(s_.cars.size());
    o.col = car_paint(rng_);
    o.col2 = rng_.chance(0.5) ? rgb(0.04, 0.04, 0.045) : o.col * 0.55f;
    o.p[0] = static_cast<float>(
        rng_.uniform() < 0.6 ? 0 : rng_.integer(1, 3));      // pattern: plain, two-tone, stripe, dirty
    o.p[1] = rng_.chance(0.15) ? 1.f : 0.f;                  // black roof
    o.p[2] = static_cast<float>(rng_.integer(4, 7));         // rim spokes
    o.p[3] = static_cast<float>(rng_.uniform(-0.25, 0.25));  // door seam offset
    car.obj = b.obj();
    Pose pose;
    pose.t = Vector3d(car.x, car.y, car.z);
    pose.ry = car.ry;
    const double c = car.clearance, hb = car.body_h, hf = hb - rng_.uniform(0.02, 0.1);
    car.hood_h = hf;
    const double nose = std::max(c + 0.22, hf - rng_.uniform(0.1, 0.2));
    const double tail = std::max(c + 0.22, hb - rng_.uniform(0.06, 0.14));
    const std::vector<Vector2d> body = {
        {-L + 0.1, -c},  {L - 0.12, -c}, {L, -c - 0.16}, {L, -nose}, {L - rng_.uniform(0.15, 0.35), -hf},
        {-L + 0.2, -hb}, {-L, -tail},    {-L, -c - 0.16}};
    const double taper = 0.05;
    b.profile_solid(pose, body, w / 2 + taper * c / (hb - c), taper / (hb - c), Mat::CarBody, local_attr);
    const double yb = -(hf - 0.02);  // sunk into the body top, which slopes from hf (front) to hb
    const std::vector<Vector2d> cab = {
        {car.cab_rb, yb}, {car.cab_fb, yb}, {car.cab_ft, -h}, {car.cab_rt, -h}};
    const double slope = (car.cab_hw_t - car.cab_hw_b) / (-h - yb);
    b.profile_solid(pose, cab, car.cab_hw_b - slope * yb, slope, Mat::CarCabin, local_attr);
    const double wz = w / 2 - 0.03, ww = 0.21;
    for (double ax : {car.axle_f, car.axle_r})
      for (double sz : {-1.0, 1.0}) {
        const Vector3d wc(ax, -car.wheel_r, sz * (wz - ww / 2));
        const Vector3d base = wc - Vector3d(0, 0, sz * ww / 2);
        b.frustum(pose, base, Vector3d(0, 0, sz), car.wheel_r, car.wheel_r, ww, 16, Mat::CarWheel,
                  [wc](const Vector3d& p, const Vector3d&) { return (p - wc).cast<float>(); });
      }
    b.finish();
    s_.cars.push_back(car);
    Caster body_c;
    body_c.c = pose.apply(Vector3d(0, -(hb + c) / 2, 0));
    body_c.half = Vector3d(L, (hb - c) / 2 + c * 0.5, w / 2 - 0.05);
    body_c.ry = car.ry;
    body_c.car = static_cast<int>(s_.cars.size()) - 1;
    add_caster(body_c, std::hypot(L, w / 2), hb);
    Caster cab_c;
    const double x0 = std::min(car.cab_rb, car.cab_rt), x1 = std::max(car.cab_fb, car.cab_ft);
    cab_c.c = pose.apply(Vector3d((x0 + x1) / 2, -(hb + h) / 2, 0));
    cab_c.half = Vector3d((x1 - x0) / 2 * 0.9, (h - hb) / 2, car.cab_hw_t);
    cab_c.ry = car.ry;
    cab_c.car = body_c.car;
    add_caster(cab_c, std::hypot(L, w / 2), h);
  }
};

}  // namespace

void Road::to_road(double x, double z, double& u, double& v) const {
  const double c = std::cos(yaw), s = std::sin(yaw);
  u = (x - x0) * c - z * s;
  v = (x - x0) * s + z * c;
}

kitti::Calib kitti_calibration() {
  // KITTI object benchmark calibration of the 2011_09_26 drives (e.g. training/calib/000107.txt).
  kitti::Calib c;
  const double f = 7.215377e+02, cx = 6.095593e+02, cy = 1.728540e+02;
  c.P[0] << f, 0, cx, 0, 0, f, cy, 0, 0, 0, 1, 0;
  c.P[1] << f, 0, cx, -3.875744e+02, 0, f, cy, 0, 0, 0, 1, 0;
  c.P[2] << f, 0, cx, 4.485728e+01, 0, f, cy, 2.163791e-01, 0, 0, 1, 2.745884e-03;
  c.P[3] << f, 0, cx, -3.395242e+02, 0, f, cy, 2.199936e+00, 0, 0, 1, 2.729905e-03;
  c.R0_rect << 9.999239e-01, 9.837760e-03, -7.445048e-03, -9.869795e-03, 9.999421e-01, -4.278459e-03,
      7.402527e-03, 4.351614e-03, 9.999631e-01;
  c.Tr_velo_to_cam << 7.533745e-03, -9.999714e-01, -6.166020e-04, -4.069766e-03, 1.480249e-02, 7.280733e-04,
      -9.998902e-01, -7.631618e-02, 9.998621e-01, 7.523790e-03, 1.480755e-02, -2.717806e-01;
  c.Tr_imu_to_velo << 9.999976e-01, 7.553071e-04, -2.035826e-03, -8.086759e-01, -7.854027e-04, 9.998898e-01,
      -1.482298e-02, 3.195559e-01, 2.024406e-03, 1.482454e-02, 9.998881e-01, -7.997231e-01;
  c.has_velo = true;
  c.has_imu = true;
  return c;
}

Scene sample_scene(uint64_t seed, int frame) { return SceneSampler(seed, frame).run(); }

World sample_world(uint64_t seed, int sequence, double reach) {
  return SceneSampler(seed, sequence, std::max(0.0, reach)).run_world();
}

std::vector<Vector3d> box_corners(double h, double w, double l, double x, double y, double z, double ry) {
  const double xs[8] = {l / 2, l / 2, -l / 2, -l / 2, l / 2, l / 2, -l / 2, -l / 2};
  const double ys[8] = {0, 0, 0, 0, -h, -h, -h, -h};
  const double zs[8] = {w / 2, -w / 2, -w / 2, w / 2, w / 2, -w / 2, -w / 2, w / 2};
  const double c = std::cos(ry), s = std::sin(ry);
  std::vector<Vector3d> out;
  for (int i = 0; i < 8; ++i)
    out.emplace_back(x + c * xs[i] + s * zs[i], y + ys[i], z - s * xs[i] + c * zs[i]);
  return out;
}

}  // namespace snvc::synth
