// CPU reference for ops/resize: PyTorch's source-index arithmetic in fp32 (as its CPU kernel does), the
// interpolation itself in double.
#include <algorithm>

#include "snvc/error.hpp"
#include "snvc/ops/resize.hpp"

namespace snvc::ops {

namespace {

struct Taps {
  int64_t i0 = 0, i1 = 0;
  double l0 = 1, l1 = 0;
};

// One axis n_in -> n_out: PyTorch's area_pixel_compute_scale / area_pixel_compute_source_index in fp32.
std::vector<Taps> axis_taps(int64_t n_in, int64_t n_out, bool align) {
  std::vector<Taps> t(static_cast<size_t>(n_out));
  float scale = 0;
  if (align)
    scale = n_out > 1 ? static_cast<float>(n_in - 1) / static_cast<float>(n_out - 1) : 0.0f;
  else
    scale = static_cast<float>(n_in) / static_cast<float>(n_out);
  for (int64_t d = 0; d < n_out; ++d) {
    float src = 0;
    if (align) {
      src = scale * static_cast<float>(d);
    } else {
      const float p = (static_cast<float>(d) + 0.5f) * scale;
      src = std::max(p - 0.5f, 0.0f);
    }
    Taps& k = t[static_cast<size_t>(d)];
    k.i0 = std::min(static_cast<int64_t>(src), n_in - 1);
    k.i1 = std::min(k.i0 + 1, n_in - 1);
    const float l1 = std::clamp(src - static_cast<float>(k.i0), 0.0f, 1.0f);
    k.l1 = l1;
    k.l0 = 1.0f - l1;
  }
  return t;
}

}  // namespace

std::vector<float> resize_linear_reference(const std::vector<float>& in, const vk::Shape& s,
                                           const vk::Shape& os, bool align) {
  if ((s.size() != 4 && s.size() != 5) || os.size() != s.size() || s[0] != os[0] || s[1] != os[1])
    throw Error("resize_linear_reference: shapes " + vk::shape_str(s) + " -> " + vk::shape_str(os) +
                " are not [N, C, (D,) H, W] with equal N and C");
  for (size_t i = 0; i < s.size(); ++i)
    if (s[i] < 1 || os[i] < 1) throw Error("resize_linear_reference: empty shape");
  if (static_cast<int64_t>(in.size()) != vk::numel(s)) throw Error("resize_linear_reference: size mismatch");
  const bool d3 = s.size() == 5;
  const int64_t Q = s[0] * s[1], Di = d3 ? s[2] : 1, Hi = s[s.size() - 2], Wi = s.back();
  const int64_t Do = d3 ? os[2] : 1, Ho = os[os.size() - 2], Wo = os.back();
  const auto tz = axis_taps(Di, Do, align), ty = axis_taps(Hi, Ho, align), tx = axis_taps(Wi, Wo, align);
  std::vector<float> out(static_cast<size_t>(vk::numel(os)));
  auto at = [&](int64_t q, int64_t z, int64_t y, int64_t x) -> double {
    return in[static_cast<size_t>(((q * Di + z) * Hi + y) * Wi + x)];
  };
  for (int64_t q = 0; q < Q; ++q)
    for (int64_t z = 0; z < Do; ++z)
      for (int64_t y = 0; y < Ho; ++y)
        for (int64_t x = 0; x < Wo; ++x) {
          const Taps &a = tz[static_cast<size_t>(z)], &b = ty[static_cast<size_t>(y)],
                     &c = tx[static_cast<size_t>(x)];
          auto plane = [&](int64_t zi) {
            return b.l0 * (c.l0 * at(q, zi, b.i0, c.i0) + c.l1 * at(q, zi, b.i0, c.i1)) +
                   b.l1 * (c.l0 * at(q, zi, b.i1, c.i0) + c.l1 * at(q, zi, b.i1, c.i1));
          };
          const double v = a.l0 * plane(a.i0) + (a.l1 != 0 ? a.l1 * plane(a.i1) : 0.0);
          out[static_cast<size_t>(((q * Do + z) * Ho + y) * Wo + x)] = static_cast<float>(v);
        }
  return out;
}

}  // namespace snvc::ops
