#include "render.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "rng.hpp"

namespace snvc::synth {

using Eigen::Vector3d;
using Eigen::Vector3f;

namespace {

float clamp01(float v) { return v < 0.f ? 0.f : (v > 1.f ? 1.f : v); }
float smoothstep(float a, float b, float x) {
  const float t = clamp01((x - a) / (b - a));
  return t * t * (3.f - 2.f * t);
}
// Fraction of a pixel of size fp covered by the band |d| < half.
float band(double d, double half, float fp) {
  return clamp01(static_cast<float>((half - std::fabs(d)) / std::max(static_cast<double>(fp), 1e-4) + 0.5));
}
double pmod(double a, double m) { return a - m * std::floor(a / m); }
Vector3f mix(const Vector3f& a, const Vector3f& b, float t) { return a + (b - a) * t; }

// World normal -> object local (inverse of a rotation ry about y).
Vector3d to_local_dir(const Vector3d& d, double ry) {
  const double c = std::cos(ry), s = std::sin(ry);
  return {c * d.x() - s * d.z(), d.y(), s * d.x() + c * d.z()};
}

Surface ground(const Scene& s, const Vector3d& X, float fp, float fpm) {
  const Road& r = s.road;
  double u, v;
  r.to_road(X.x(), X.z(), u, v);
  const float x = static_cast<float>(X.x()), z = static_cast<float>(X.z());
  Surface o;
  const double kr = r.half_total(0), kl = r.half_total(1);
  const bool in_cross = r.cross && std::fabs(v - r.cross_v) < r.cross_w / 2;
  if ((u <= kr && u >= -kl) || in_cross) {
    const float n1 = fbm2(x, z, 4.0f, 6, fpm);
    const float grain = fbm2(x + 31.f, z + 17.f, 0.12f, 3, fpm);
    const float patch = noise2(x / 7.f + 3.f, z / 7.f - 5.f);
    Vector3f col = r.asphalt * (0.72f + 0.55f * n1) * (0.82f + 0.36f * grain);
    col *= 1.f - 0.18f * smoothstep(0.66f, 0.74f, patch);
    float paint = 0.f;
    if (!in_cross) {
      if (std::fabs(u) < r.half_drive) {
        const double lu = pmod(u + r.half_drive, r.lane_w) - r.lane_w / 2;
        col *= 1.f - 0.08f * band(std::fabs(lu) - 0.85, 0.3, fp);
      }
      const int opp = (r.two_way && r.lanes > 1) ? r.lanes / 2 : 0;
      for (int k = 1; k < r.lanes; ++k) {
        const double uk = -r.half_drive + k * r.lane_w;
        const bool centre = r.two_way && k == opp;
        const float m = band(u - uk, centre ? 0.08 : 0.06, fp);
        if (m <= 0.f) continue;
        const float dash = centre && r.lanes >= 4 ? 1.f : band(pmod(v, 9.0) - 1.5, 1.5, fpm);
        paint = std::max(paint, m * dash);
      }
      for (int side = 0; side < 2; ++side) {
        const double sg = side == 0 ? 1.0 : -1.0;
        if (r.park_w[side] > 0) {
          paint = std::max(paint, band(u - sg * r.half_drive, 0.06, fp));
          const double a = sg * u - r.half_drive;
          if (a > 0 && a < r.park_w[side] * 0.8)
            paint = std::max(paint, band(pmod(v, 5.5) - 0.05, 0.05, fpm));
        } else {
          paint = std::max(paint, band(u - sg * (r.half_drive - 0.25), 0.06, fp));
        }
      }
      if (r.cross) {
        const double v0 = r.cross_v - r.cross_w / 2;
        if (r.zebra && v > v0 - 4.5 && v < v0 - 0.8 && std::fabs(u) < r.half_drive)
          paint = std::max(paint, band(pmod(u + 100.0, 1.0) - 0.5, 0.25, fp));
        if (v > v0 - 5.6 && v < v0 - 5.1 && u > (r.two_way ? 0.0 : -r.half_drive) && u < r.half_drive)
          paint = std::max(paint,
                           clamp01(static_cast<float>(std::min(v - (v0 - 5.6), (v0 - 5.1) - v) / fpm + 0.5)));
      }
    }
    const float wear = 0.65f + 0.35f * noise2(x * 1.3f, z * 1.3f);
    o.albedo = mix(col, Vector3f(0.80f, 0.80f, 0.78f), paint * wear);
    o.reflectance = 0.12f + 0.08f * n1 + 0.55f * paint;
    return o;
  }
  const double au = u > 0 ? u - kr : -kl - u;  // distance beyond the kerb
  if (au < r.sidewalk_w) {
    if (au < 0.18) {
      o.albedo = r.walk * (1.15f * (0.9f + 0.2f * fbm2(x, z, 0.5f, 3, fpm))) *
                 (1.f - 0.3f * band(pmod(v, 1.0), 0.01, fpm));
    } else {
      const double tile = 0.3;
      const float joint = std::max(band(pmod(au, tile) - tile / 2, tile / 2 - 0.012, fp) < 1.f
                                       ? 1.f - band(pmod(au, tile) - tile / 2, tile / 2 - 0.012, fp)
                                       : 0.f,
                                   1.f - band(pmod(v, tile) - tile / 2, tile / 2 - 0.012, fpm));
      const float hv = hash01(static_cast<uint64_t>(std::floor(au / tile) + 1000),
                              static_cast<uint64_t>(std::floor(v / tile) + 100000));
      o.albedo =
          r.walk * ((0.9f + 0.2f * hv) * (0.85f + 0.3f * fbm2(x, z, 1.5f, 4, fpm)) * (1.f - 0.35f * joint));
    }
    o.reflectance = 0.3f;
    return o;
  }
  if (r.verge_grass) {
    const float g = fbm2(x, z, 2.0f, 7, fpm);
    o.albedo = r.verge * (0.5f + 1.0f * g);
    o.albedo.x() += 0.06f * smoothstep(0.55f, 0.75f, noise2(x * 0.2f, z * 0.2f));
  } else {
    o.albedo = r.verge * (0.7f + 0.6f * fbm2(x, z, 2.5f, 6, fpm));
  }
  o.reflectance = 0.35f;
  return o;
}

// Licence-plate-like texture: light plate with dark glyphs; (pu, pv) in [0,1]^2 over the plate.
float plate_ink(double pu, double pv, uint32_t seed) {
  const int ch = static_cast<int>(pu * 8.0);
  const double cu = pu * 8.0 - ch, cv = pv;
  if (cv < 0.18 || cv > 0.82 || cu < 0.15 || cu > 0.85 || ch == 0) return 0.f;
  const int cell = static_cast<int>(cu * 3) + 3 * static_cast<int>((cv - 0.18) / 0.64 * 5);
  return hash01(seed, static_cast<uint64_t>(ch), static_cast<uint64_t>(cell)) < 0.55f ? 1.f : 0.f;
}

Surface car_body(const Scene& s, const Obj& ob, const Tri& t, const Vector3d& a, float fp) {
  const Car& car = s.cars[static_cast<size_t>(ob.car)];
  const Vector3d nl = to_local_dir(t.n.cast<double>(), car.ry);
  const double lx = a.x(), up = -a.y(), lz = a.z();
  Surface o;
  Vector3f paint = ob.col;
  const int pattern = static_cast<int>(ob.p[0]);
  if (pattern == 1 && up < car.clearance + 0.38) paint = ob.col2;
  if (pattern == 2 && ((nl.y() < -0.5 && std::fabs(lz) < 0.16 && std::fabs(lz) > 0.05) ||
                       (std::fabs(nl.z()) > 0.5 && up > car.body_h - 0.3 && up < car.body_h - 0.22)))
    paint = ob.col2;
  // Paint texture (dirt, wear, flakes) down to ~1.5 cm, so that even plain cars have detail to match.
  const float flake = fbm2(static_cast<float>(lx * 3 + lz), static_cast<float>(up * 3 + lz * 2), 0.5f, 6, fp);
  paint *= 0.82f + 0.36f * flake;
  if (pattern == 3)
    paint = mix(
        paint, Vector3f(0.35f, 0.3f, 0.22f),
        0.5f * smoothstep(0.45f, 0.7f, fbm2(static_cast<float>(lx), static_cast<float>(up), 0.5f, 4, fp)) *
            clamp01(static_cast<float>(1.3 - up * 1.5)));
  o.albedo = paint;
  o.spec = 0.35f;
  o.shininess = 40.f;
  o.reflectance = 0.25f + 0.3f * (paint.sum() / 3.f);
  const double hw = car.w / 2, c = car.clearance;
  const Vector3f black(0.04f, 0.04f, 0.045f);
  if (nl.x() > 0.55) {  // front
    if (up < c + 0.1) o.albedo = black, o.spec = 0.05f;
    if (std::fabs(lz) > hw - 0.48 && std::fabs(lz) < hw - 0.07 && up > car.hood_h - 0.3 &&
        up < car.hood_h - 0.12)
      o.albedo = Vector3f(0.85f, 0.85f, 0.8f), o.spec = 0.8f, o.reflectance = 0.7f;
    else if (std::fabs(lz) < hw - 0.55 && up > c + 0.3 && up < car.hood_h - 0.12)
      o.albedo = black * (pmod(up, 0.05) < 0.025 ? 1.f : 2.5f), o.spec = 0.1f;
    if (std::fabs(lz) < 0.26 && up > c + 0.1 && up < c + 0.22) {
      o.albedo = plate_ink((lz + 0.26) / 0.52, (up - c - 0.1) / 0.12, ob.hash) > 0
                     ? black
                     : Vector3f(0.85f, 0.85f, 0.82f);
      o.reflectance = 0.9f;
    }
  } else if (nl.x() < -0.55) {  // rear
    if (up < c + 0.12) o.albedo = black, o.spec = 0.05f;
    if (std::fabs(lz) > hw - 0.42 && std::fabs(lz) < hw - 0.05 && up > car.body_h - 0.32 &&
        up < car.body_h - 0.1)
      o.albedo = (std::fabs(lz) > hw - 0.16 && up < car.body_h - 0.25) ? Vector3f(0.8f, 0.6f, 0.2f)
                                                                       : Vector3f(0.55f, 0.04f, 0.03f),
      o.spec = 0.7f, o.reflectance = 0.8f;
    if (std::fabs(lz) < 0.26 && up > c + 0.28 && up < c + 0.4) {
      o.albedo = plate_ink((lz + 0.26) / 0.52, (up - c - 0.28) / 0.12, ob.hash + 1) > 0
                     ? black
                     : Vector3f(0.85f, 0.85f, 0.82f);
      o.reflectance = 0.9f;
    }
  } else if (std::fabs(nl.z()) > 0.5) {  // sides
    for (double ax : {car.axle_f, car.axle_r})
      if (std::hypot(lx - ax, up - car.wheel_r) < car.wheel_r + 0.07)
        o.albedo = Vector3f(0.02f, 0.02f, 0.02f), o.spec = 0.f;
    const double off = ob.p[3] * 0.1;
    const double seams[2] = {car.cab_fb - 0.05 + off, (car.cab_fb + car.cab_rb) / 2 + off};
    if (up > c + 0.08 && up < car.body_h - 0.02)
      for (double sx : seams) {
        o.albedo *= 1.f - 0.6f * band(lx - sx, 0.006, fp);
        if (std::fabs(lx - (sx - 0.3)) < 0.1 && std::fabs(up - (car.body_h - 0.13)) < 0.02)
          o.albedo = black * 2.f;
      }
    if (up < c + 0.07) o.albedo = black * 1.5f;
    if (std::fabs(up - (c + 0.36)) < 0.025) o.albedo *= 0.55f;  // rubbing strip
  }
  return o;
}

Surface car_cabin(const Scene& s, const Obj& ob, const Tri& t, const Vector3d& a, float fp) {
  const Car& car = s.cars[static_cast<size_t>(ob.car)];
  const Vector3d nl = to_local_dir(t.n.cast<double>(), car.ry);
  const double lx = a.x(), up = -a.y(), lz = a.z();
  Surface o;
  o.albedo = ob.col * (0.9f + 0.2f * fbm2(static_cast<float>(lx * 3 + lz), static_cast<float>(up * 3 + lz),
                                          0.4f, 4, fp));
  o.spec = 0.35f;
  o.shininess = 40.f;
  o.reflectance = 0.3f;
  if (ob.p[1] > 0) o.albedo = ob.col2;
  if (nl.y() < -0.9) return o;  // roof
  const double yb = car.hood_h - 0.02, h = car.h;
  const double sfrac = std::clamp((up - yb) / (h - yb), 0.0, 1.0);
  const double xf = car.cab_fb + (car.cab_ft - car.cab_fb) * sfrac,
               xr = car.cab_rb + (car.cab_rt - car.cab_rb) * sfrac;
  const double hw = car.cab_hw_b + (car.cab_hw_t - car.cab_hw_b) * sfrac;
  bool glass = false;
  if (std::fabs(nl.z()) > 0.5) {
    const double xb = (xf + xr) / 2 + ob.p[3] * 0.2;
    glass = up > yb + 0.07 && up < h - 0.07 && lx > xr + 0.1 && lx < xf - 0.08 && std::fabs(lx - xb) > 0.05;
  } else {
    glass = std::fabs(lz) < hw - 0.08 && up > yb + 0.05 && up < h - 0.06;
  }
  if (glass) {
    // Dark glass with the interior (seats, head rests) showing through as blotches.
    const float n = fbm2(static_cast<float>(lx * 2 + lz), static_cast<float>(up * 2 - lz), 0.3f, 5, fp);
    o.albedo = Vector3f(0.03f, 0.035f, 0.045f) * (0.4f + 1.6f * n * n * 2.f);
    o.glass = 1.f;
    o.spec = 0.9f;
    o.shininess = 80.f;
    o.reflectance = 0.05f;
  }
  return o;
}

Surface car_wheel(const Obj& ob, const Tri& t, const Vector3d& a, const Scene& s, float fp) {
  const Car& car = s.cars[static_cast<size_t>(ob.car)];
  const Vector3d nl = to_local_dir(t.n.cast<double>(), car.ry);
  Surface o;
  o.albedo =
      Vector3f(0.035f, 0.035f, 0.037f) *
      (0.8f + 0.4f * fbm2(static_cast<float>(a.x() * 5), static_cast<float>(a.y() * 5 + a.z()), 0.2f, 3, fp));
  o.reflectance = 0.08f;
  if (std::fabs(nl.z()) > 0.9) {
    const double rr = std::hypot(a.x(), a.y()) / car.wheel_r;
    if (rr < 0.64) {
      const double ang = std::atan2(a.y(), a.x());
      const bool spoke = std::cos(ob.p[2] * ang) > 0.25 || rr < 0.18 || rr > 0.58;
      o.albedo = spoke ? Vector3f(0.55f, 0.56f, 0.58f) : Vector3f(0.06f, 0.06f, 0.06f);
      o.spec = 0.5f;
      o.reflectance = 0.4f;
    }
  }
  return o;
}

Surface facade(const Obj& ob, const Vector3d& a, float fp) {
  Surface o;
  const double u = a.x(), hgt = a.y();
  const int style = static_cast<int>(ob.p[4]);
  const double fh = ob.p[0], ww = ob.p[1], sp = ob.p[2], wh = ob.p[3];
  const float fu = static_cast<float>(u), fv = static_cast<float>(hgt);
  Vector3f wall = ob.col * (0.8f + 0.4f * fbm2(fu + static_cast<float>(a.z()) * 50.f, fv, 3.f, 6, fp));
  if (style == 1) {  // brick
    const double row = std::floor(hgt / 0.075);
    const double bu = pmod(u + (static_cast<int>(row) % 2) * 0.125, 0.25);
    const float mortar =
        std::max(1.f - band(pmod(hgt, 0.075) - 0.0375, 0.03, fp), 1.f - band(bu - 0.125, 0.115, fp));
    const float hv = hash01(
        static_cast<uint64_t>(row + 10000),
        static_cast<uint64_t>(std::floor((u + (static_cast<int>(row) % 2) * 0.125) / 0.25) + 10000), ob.hash);
    wall = wall * (0.85f + 0.3f * hv);
    wall = mix(wall, Vector3f(0.6f, 0.58f, 0.55f), mortar * 0.7f);
  } else if (style == 3) {
    wall *= 1.f - 0.4f * (1.f - band(pmod(u, 1.2) - 0.6, 0.58, fp));
  }
  o.albedo = wall;
  o.reflectance = 0.3f;
  if (hgt < 0.35) {
    o.albedo = wall * 0.6f;
    return o;
  }
  const int floor_i = static_cast<int>(std::floor(hgt / fh));
  const int col_i = static_cast<int>(std::floor(u / sp));
  bool win = false;
  double du = 0, dv = 0, wwid = ww, whgt = wh;
  if (style == 2) {  // curtain wall
    du = pmod(u, 1.5);
    dv = pmod(hgt, fh);
    wwid = 1.42;
    whgt = fh - 0.35;
    win = du > 0.04 && du < 1.46 && dv > 0.3 && dv < fh - 0.05;
  } else if (floor_i == 0 && ob.p[5] > 0) {
    du = pmod(u, 5.0);
    dv = hgt;
    win = du > 0.4 && du < 4.6 && hgt > 0.5 && hgt < 2.8;
    wwid = 4.2;
    whgt = 2.3;
  } else {
    du = u - col_i * sp - (sp - ww) / 2;
    dv = hgt - floor_i * fh - 0.9;
    win = du > 0 && du < ww && dv > 0 && dv < wh;
  }
  if (win) {
    const float hv =
        hash01(static_cast<uint64_t>(col_i + 5000), static_cast<uint64_t>(floor_i + 5000), ob.hash);
    const bool frame =
        du < 0.06 || du > wwid - 0.06 || dv < 0.06 || dv > whgt - 0.06 || std::fabs(du - wwid / 2) < 0.03;
    if (frame && style != 2) {
      o.albedo = Vector3f(0.75f, 0.75f, 0.72f);
    } else {
      o.albedo = Vector3f(0.06f, 0.07f, 0.09f) * (0.6f + 2.2f * hv) +
                 Vector3f(0.1f, 0.08f, 0.05f) * (hv > 0.8f ? 1.f : 0.f);
      o.glass = style == 2 ? 0.8f : 0.5f;
      o.spec = 0.6f;
      o.shininess = 60.f;
      o.reflectance = 0.1f;
    }
  } else if (style != 2 && std::fabs(hgt - floor_i * fh) < 0.1 && floor_i > 0) {
    o.albedo = wall * 0.8f;  // floor band
  }
  return o;
}

Surface generic(const Scene& s, const Obj& ob, const Tri& t, const Vector3d& a, float fp) {
  (void)s;
  Surface o;
  const float fx = static_cast<float>(a.x()), fy = static_cast<float>(a.y()), fz = static_cast<float>(a.z());
  switch (t.mat) {
    case Mat::Roof:
      o.albedo = ob.col2 * (0.75f + 0.5f * fbm2(fx, fy, 2.f, 5, fp));
      o.reflectance = 0.25f;
      break;
    case Mat::Bark:
      o.albedo = ob.col2 * (0.6f + 0.8f * fbm2(fx * 4 + fz * 4, fy, 0.3f, 4, fp));
      o.reflectance = 0.3f;
      break;
    case Mat::Foliage: {
      const float n = fbm2(fx + fz * 0.7f, fy + fz * 0.3f, 0.5f, 5, fp);
      o.albedo = ob.col * (0.35f + 1.3f * n);
      o.albedo.x() += 0.05f * smoothstep(0.6f, 0.8f, n);
      o.reflectance = 0.45f;
      break;
    }
    case Mat::Metal:
      o.albedo = ob.col * (0.85f + 0.3f * fbm2(fx + fz, fy, 0.5f, 3, fp));
      o.spec = 0.5f;
      o.reflectance = 0.5f;
      break;
    case Mat::Sign: {
      o.albedo = Vector3f(0.85f, 0.85f, 0.85f);
      const double r = std::hypot(a.z(), a.y() + 2.4);
      if (r < 0.22) o.albedo = ob.col2;
      if (r < 0.12 && std::fabs(a.y() + 2.4) < 0.04) o.albedo = Vector3f(0.9f, 0.9f, 0.9f);
      o.reflectance = 0.95f;
      break;
    }
    case Mat::Plastic: {
      o.albedo = ob.col * (0.85f + 0.3f * fbm2(fx + fz, fy, 0.3f, 3, fp));
      if (ob.p[1] == 1 && std::fmod(-fy + 10.f, 0.25f) < 0.1f) o.albedo = ob.col2;
      if (ob.p[1] == 2 && pmod(a.x() - a.y(), 0.5) < 0.25) o.albedo = ob.col2;
      o.spec = 0.2f;
      o.reflectance = 0.5f;
      break;
    }
    case Mat::Backdrop:
      o.albedo = ob.col * (0.5f + 1.0f * fbm2(fx, fy, 12.f, 6, fp));
      o.reflectance = 0.3f;
      break;
    default:
      o.albedo = ob.col;
  }
  return o;
}

bool ray_caster(const Caster& k, const Vector3d& X, const Vector3d& L) {
  const Vector3d p = X - k.c;
  if (k.sphere) {
    const double r = k.half.x(), b = p.dot(L), c = p.squaredNorm() - r * r;
    const double disc = b * b - c;
    return disc > 0 && (-b + std::sqrt(disc)) > 0;
  }
  const Vector3d o = to_local_dir(p, k.ry), d = to_local_dir(L, k.ry);
  double t0 = 1e-4, t1 = 1e9;
  for (int i = 0; i < 3; ++i) {
    if (std::fabs(d[i]) < 1e-12) {
      if (std::fabs(o[i]) > k.half[i]) return false;
      continue;
    }
    double a = (-k.half[i] - o[i]) / d[i], b = (k.half[i] - o[i]) / d[i];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
    if (t0 > t1) return false;
  }
  return true;
}

float sun_visibility(const Scene& s, const Vector3d& X) {
  const Vector3d L = s.light.sun_dir.cast<double>();
  for (const Caster& k : s.casters) {
    if (X.x() < k.lo_x || X.x() > k.hi_x || X.z() < k.lo_z || X.z() > k.hi_z) continue;
    if (ray_caster(k, X, L)) return 0.f;
  }
  return 1.f;
}

float car_contact(const Scene& s, const Vector3d& X) {
  float ao = 1.f;
  for (const Car& c : s.cars) {
    const double dx0 = X.x() - c.x, dz0 = X.z() - c.z;
    if (std::fabs(dx0) > c.l + 1 || std::fabs(dz0) > c.l + 1) continue;
    const Vector3d d = to_local_dir(Vector3d(dx0, 0, dz0), c.ry);
    const double ex = std::max(0.0, std::fabs(d.x()) - c.l / 2 + 0.1),
                 ez = std::max(0.0, std::fabs(d.z()) - c.w / 2 + 0.1);
    const double dist = std::hypot(ex, ez);
    ao = std::min(ao, static_cast<float>(1.0 - 0.75 * std::exp(-dist / 0.22)));
  }
  return ao;
}

Vector3f sky(const Light& L, const Vector3d& dir_in) {
  const Vector3d d = dir_in.normalized();
  const double el = std::asin(std::clamp(-d.y(), -1.0, 1.0));
  const float t = clamp01(static_cast<float>(el / 0.7));
  Vector3f c = mix(L.sky_horizon, L.sky_zenith, std::pow(t, 0.6f));
  if (el > 0) {
    const double k = 1.0 / (-d.y() + 0.08);
    const float cl = fbm2(static_cast<float>(d.x() * k * 3), static_cast<float>(d.z() * k * 3), 2.0f, 5, 0.f);
    const float cover = smoothstep(1.f - L.clouds * 0.8f - 0.25f, 1.f - L.clouds * 0.8f + 0.05f, cl);
    c = mix(c, Vector3f(0.88f, 0.88f, 0.9f) * (0.8f + 0.3f * cl), cover * 0.9f);
  }
  const double sd = std::max(0.0, d.dot(L.sun_dir.cast<double>()));
  c += L.sun * static_cast<float>(0.6 * std::pow(sd, 300.0) + 0.08 * std::pow(sd, 8.0));
  return c;
}

Vector3f shade(const Scene& s, const Tri& t, const Vector3d& X, const Vector3d& C, float fp, float fpm) {
  const Surface sf = surface_at(s, t, X, fp, fpm);
  const Light& L = s.light;
  const Vector3f n = t.n;
  const Vector3d Vd = (C - X).normalized();
  const Vector3f V = Vd.cast<float>();
  float shadow = 1.f, ao = 1.f;
  if (t.mat == Mat::Ground) {
    shadow = sun_visibility(s, X);
    ao = car_contact(s, X);
  }
  const float ndl = std::max(0.f, n.dot(L.sun_dir));
  const float hemi = 0.6f + 0.4f * (-n.y());
  Vector3f col =
      sf.albedo.cwiseProduct(L.ambient * (hemi * ao) + L.sun * (ndl * shadow * std::min(1.f, ao * 1.3f)));
  if (sf.spec > 0 && ndl > 0) {
    const Vector3f H = (L.sun_dir + V).normalized();
    col += L.sun * (sf.spec * 0.25f * std::pow(std::max(0.f, n.dot(H)), sf.shininess) * shadow);
  }
  if (sf.glass > 0) {
    const Vector3f R = -V + 2.f * n.dot(V) * n;
    const Vector3f env = R.y() < 0 ? sky(L, R.cast<double>()) : Vector3f(0.12f, 0.12f, 0.12f);
    const float ct = clamp01(n.dot(V));
    const float fres = (0.12f + 0.5f * std::pow(1.f - ct, 3.f)) * sf.glass;
    col = col * (1.f - fres) + env * (fres * 0.55f);
  }
  const float k = std::exp(-static_cast<float>((X - C).norm()) / L.haze);
  return col * k + L.sky_horizon * (1.f - k);
}

}  // namespace

Camera make_camera(const Eigen::Matrix<double, 3, 4>& P, int W, int H, int ss, int margin_x, int margin_y) {
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
  S(0, 0) = S(1, 1) = ss;
  S(0, 2) = (ss - 1) / 2.0 + ss * margin_x;
  S(1, 2) = (ss - 1) / 2.0 + ss * margin_y;
  Camera c;
  c.P = S * P;
  c.width = (W + 2 * margin_x) * ss;
  c.height = (H + 2 * margin_y) * ss;
  c.Minv = c.P.leftCols<3>().inverse();
  c.centre = -c.Minv * c.P.col(3);
  return c;
}

void rasterize(const std::vector<Tri>& tris, const Camera& cam, VisBuffer& vb, int begin, int end) {
  vb.width = cam.width;
  vb.height = cam.height;
  vb.tri.assign(static_cast<size_t>(cam.width) * cam.height, -1);
  vb.inv_w.assign(static_cast<size_t>(cam.width) * cam.height, 0.f);
  if (end < 0) end = static_cast<int>(tris.size());
  for (int i = begin; i < end; ++i)
    detail::raster_tri(tris[static_cast<size_t>(i)], cam, [&](int x, int y, float iw) {
      const size_t k = static_cast<size_t>(y) * cam.width + x;
      if (iw > vb.inv_w[k]) {
        vb.inv_w[k] = iw;
        vb.tri[k] = i;
      }
    });
}

Vector3d ray_hit(const Camera& cam, const Tri& t, double x, double y) {
  const Vector3d d = cam.Minv * Vector3d(x, y, 1.0);
  const Vector3d n = t.n.cast<double>();
  const double den = n.dot(d);
  const double s = std::fabs(den) < 1e-15 ? 0.0 : n.dot(t.p[0].cast<double>() - cam.centre) / den;
  return cam.centre + s * d;
}

Surface surface_at(const Scene& s, const Tri& t, const Vector3d& X, float fp, float fp_max) {
  const Obj& ob = s.objs[static_cast<size_t>(t.obj)];
  if (fp_max < fp) fp_max = fp;
  if (t.mat == Mat::Ground) return ground(s, X, fp, fp_max);
  fp = fp_max;
  // Barycentric interpolation of the material coordinates at X.
  const Vector3d p0 = t.p[0].cast<double>(), v0 = t.p[1].cast<double>() - p0, v1 = t.p[2].cast<double>() - p0,
                 v2 = X - p0;
  const double d00 = v0.dot(v0), d01 = v0.dot(v1), d11 = v1.dot(v1), d20 = v2.dot(v0), d21 = v2.dot(v1);
  const double den = d00 * d11 - d01 * d01;
  const double b1 = den != 0 ? (d11 * d20 - d01 * d21) / den : 0,
               b2 = den != 0 ? (d00 * d21 - d01 * d20) / den : 0;
  const Vector3d a =
      (t.a[0].cast<double>() * (1 - b1 - b2) + t.a[1].cast<double>() * b1 + t.a[2].cast<double>() * b2);
  switch (t.mat) {
    case Mat::CarBody:
      return car_body(s, ob, t, a, fp);
    case Mat::CarCabin:
      return car_cabin(s, ob, t, a, fp);
    case Mat::CarWheel:
      return car_wheel(ob, t, a, s, fp);
    case Mat::Facade:
      return facade(ob, a, fp);
    default:
      return generic(s, ob, t, a, fp);
  }
}

RenderOutput render(const Scene& scene, const Eigen::Matrix<double, 3, 4>& P, int ss) {
  const int W = scene.width, H = scene.height;
  const Camera cam = make_camera(P, W, H, ss);
  static thread_local VisBuffer vb;  // reused: fresh pages for 30 MB per view cost more than the rasterizing
  rasterize(scene.tris, cam, vb);
  const int SW = cam.width;
  RenderOutput out;
  out.object = cv::Mat(cam.height, SW, CV_32S);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < SW; ++x) {
      const int ti = vb.tri[static_cast<size_t>(y) * SW + x];
      out.object.at<int32_t>(y, x) = ti < 0 ? -1 : scene.tris[static_cast<size_t>(ti)].obj;
    }
  out.image = cv::Mat(H, W, CV_8UC3);
  out.depth = cv::Mat(H, W, CV_32F);
  // Exposure, a soft shoulder (extended Reinhard, white point kWhite: highlights keep their texture instead
  // of clipping) and gamma encoding, through a table applied to the linear average of a pixel's samples.
  constexpr float kMaxIn = 4.f, kWhite = 2.5f, kGain = 1.45f;
  static thread_local std::vector<uint8_t> lut;
  static thread_local float lut_gamma = 0.f;
  constexpr int kLut = 16384;
  if (lut_gamma != scene.light.gamma) {
    lut.resize(kLut + 1);
    for (int i = 0; i <= kLut; ++i) {
      const double x = kGain * kMaxIn * i / static_cast<double>(kLut);
      const double y = std::min(1.0, x * (1.0 + x / (kWhite * kWhite)) / (1.0 + x));
      lut[static_cast<size_t>(i)] =
          static_cast<uint8_t>(std::lround(255.0 * std::pow(y, 1.0 / scene.light.gamma)));
    }
    lut_gamma = scene.light.gamma;
  }
  const float expo = scene.light.exposure;
  const double f_ss = cam.P(0, 0);
  // Shades the point of triangle ti seen through canvas position (x, y); pixel footprint from focal length f.
  auto shade_at = [&](int ti, double x, double y, double f, float& z) -> Vector3f {
    if (ti < 0) {
      z = 0.f;
      return sky(scene.light, cam.Minv * Vector3d(x, y, 1.0));
    }
    const Tri& t = scene.tris[static_cast<size_t>(ti)];
    const Vector3d X = ray_hit(cam, t, x, y);
    const Vector3d ray = X - cam.centre;
    const double dist = ray.norm();
    const double cosang = std::fabs(t.n.cast<double>().dot(ray)) / std::max(dist, 1e-9);
    const float fp = static_cast<float>(dist / f);
    z = static_cast<float>(X.z());
    return shade(scene, t, X, cam.centre, fp, fp / static_cast<float>(std::max(cosang, 0.08)));
  };
  const int n = ss * ss;
  std::vector<int> tis(static_cast<size_t>(n));
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      bool same = true;
      for (int j = 0; j < ss; ++j)
        for (int i = 0; i < ss; ++i) {
          const int ti = vb.tri[static_cast<size_t>(y * ss + j) * SW + (x * ss + i)];
          tis[static_cast<size_t>(j * ss + i)] = ti;
          same = same && ti == tis[0];
        }
      Vector3f acc(0, 0, 0);
      float depth = 0.f;
      if (same) {
        // All samples on one triangle (or all sky): one shading sample at the pixel centre, band-limited to
        // the pixel's footprint; the planar depth at the centre equals the harmonic mean of the samples'
        // depths.
        acc = shade_at(tis[0], x * ss + (ss - 1) / 2.0, y * ss + (ss - 1) / 2.0, f_ss / ss, depth);
      } else {
        // Geometry edge inside the pixel: shade every sample (antialiasing).
        double inv_z = 0;
        bool valid = true;
        const int o0 = out.object.at<int32_t>(y * ss, x * ss);
        for (int j = 0; j < ss; ++j)
          for (int i = 0; i < ss; ++i) {
            float z = 0.f;
            acc += shade_at(tis[static_cast<size_t>(j * ss + i)], x * ss + i, y * ss + j, f_ss, z);
            if (z <= 0 || out.object.at<int32_t>(y * ss + j, x * ss + i) != o0)
              valid = false;
            else
              inv_z += 1.0 / z;
          }
        acc /= static_cast<float>(n);
        depth = valid ? static_cast<float>(n / inv_z) : 0.f;
      }
      acc *= expo;
      auto& px = out.image.at<cv::Vec3b>(y, x);
      for (int ch = 0; ch < 3; ++ch)
        px[2 - ch] =
            lut[static_cast<size_t>(std::lround(std::min(std::max(acc[ch], 0.f), kMaxIn) / kMaxIn * kLut))];
      out.depth.at<float>(y, x) = depth;
    }
  return out;
}

}  // namespace snvc::synth
