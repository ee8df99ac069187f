// Deterministic random numbers and procedural noise for the scene generator.
// Everything is computed with our own arithmetic (no std::*_distribution, whose results differ between
// standard libraries), so a seed gives the same dataset with any compiler.
#pragma once
#include <cmath>
#include <cstdint>

namespace snvc::synth {

// SplitMix64: small, fast, good enough for scene sampling; also used to derive per-frame seeds.
inline uint64_t mix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

class Rng {
 public:
  explicit Rng(uint64_t seed) : s_(mix64(seed)) {}
  uint64_t next() { return mix64(s_++); }
  // Uniform in [0, 1).
  double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  // Integer in [a, b] inclusive.
  int integer(int a, int b) { return a + static_cast<int>(uniform() * (b - a + 1)); }
  bool chance(double p) { return uniform() < p; }
  // Standard normal (Box-Muller, one value per call).
  double normal() {
    double u1 = uniform();
    if (u1 < 1e-300) u1 = 1e-300;
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * uniform());
  }
  double normal(double mean, double sd) { return mean + sd * normal(); }
  // Normal truncated to mean +- k*sd (resampled).
  double normal_clipped(double mean, double sd, double k) {
    for (;;) {
      double z = normal();
      if (std::fabs(z) <= k) return mean + sd * z;
    }
  }

 private:
  uint64_t s_;
};

// Hash of integers to [0, 1).
inline float hash01(uint64_t a, uint64_t b = 0, uint64_t c = 0) {
  return static_cast<float>(mix64(a * 0x632BE59BD9B4E019ull ^ mix64(b + 0x85157AF5ull * c)) >> 40) *
         (1.0f / 16777216.0f);
}

// The 256 x 256 random lattice of the value noise (fixed seed).
const float* noise_lattice();

// Value noise on a 256x256 periodic lattice, bilinear with smoothstep; values in [0, 1].
inline float noise2(float u, float v) {
  static const float* L = noise_lattice();
  const float fu = std::floor(u), fv = std::floor(v);
  const int iu = static_cast<int>(static_cast<int64_t>(fu) & 255),
            iv = static_cast<int>(static_cast<int64_t>(fv) & 255);
  const int iu1 = (iu + 1) & 255, iv1 = (iv + 1) & 255;
  float tu = u - fu, tv = v - fv;
  tu = tu * tu * (3.f - 2.f * tu);
  tv = tv * tv * (3.f - 2.f * tv);
  const float a = L[iv * 256 + iu], b = L[iv * 256 + iu1], c = L[iv1 * 256 + iu], d = L[iv1 * 256 + iu1];
  const float ab = a + (b - a) * tu, cd = c + (d - c) * tu;
  return ab + (cd - ab) * tv;
}

// Fractal sum of `octaves` noise layers starting at wavelength `wavelength` (same units as u, v), halving
// each octave; layers whose wavelength is below 2*footprint (the size of a pixel on the surface) are faded
// out, so distant surfaces do not alias. Result roughly in [0, 1], mean 0.5.
inline float fbm2(float u, float v, float wavelength, int octaves, float footprint) {
  float sum = 0.f, norm = 0.f, amp = 1.f, wl = wavelength;
  const float fp = footprint > 1e-6f ? footprint : 1e-6f;
  for (int o = 0; o < octaves; ++o) {
    // Fade: full weight when the wavelength is >= 4 pixels, none at <= 2 pixels.
    float k = (wl / fp - 2.f) * 0.5f;
    k = k < 0.f ? 0.f : (k > 1.f ? 1.f : k);
    if (k > 0.f) {
      const float n = noise2(u / wl + 17.3f * static_cast<float>(o), v / wl - 9.1f * static_cast<float>(o));
      sum += amp * (k * n + (1.f - k) * 0.5f);
    } else {
      sum += amp * 0.5f;
    }
    norm += amp;
    amp *= 0.55f;
    wl *= 0.5f;
  }
  return sum / norm;
}

}  // namespace snvc::synth
