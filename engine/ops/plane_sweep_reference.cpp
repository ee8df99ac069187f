// CPU reference for ops/plane_sweep: the spec's formula, evaluated in double.
#include <cmath>

#include "snvc/error.hpp"
#include "snvc/ops/plane_sweep.hpp"

namespace snvc::ops {

std::vector<float> plane_sweep_reference(const std::vector<float>& left, const std::vector<float>& right,
                                         const vk::Shape& fs, const std::vector<float>& shifts, int64_t D) {
  if (fs.size() != 4 || static_cast<int64_t>(left.size()) != vk::numel(fs) || left.size() != right.size())
    throw Error("plane_sweep_reference: left and right must both be [N, C, H, W] = " + vk::shape_str(fs));
  const int64_t N = fs[0], C = fs[1], H = fs[2], W = fs[3], HW = H * W;
  if (D < 1 || static_cast<int64_t>(shifts.size()) != N * D)
    throw Error("plane_sweep_reference: shifts must be [N, planes]");
  std::vector<float> out(static_cast<size_t>(N * 2 * C * D * HW));
  for (int64_t n = 0; n < N; ++n)
    for (int64_t c = 0; c < C; ++c)
      for (int64_t k = 0; k < D; ++k) {
        const double s = shifts[static_cast<size_t>(n * D + k)];
        const float* l = &left[static_cast<size_t>((n * C + c) * HW)];
        const float* r = &right[static_cast<size_t>((n * C + c) * HW)];
        float* ol = &out[static_cast<size_t>(((n * 2 * C + c) * D + k) * HW)];
        float* orr = &out[static_cast<size_t>(((n * 2 * C + C + c) * D + k) * HW)];
        for (int64_t h = 0; h < H; ++h)
          for (int64_t w = 0; w < W; ++w) {
            ol[h * W + w] = l[h * W + w];
            const double x = static_cast<double>(w) - s;
            double v = 0;
            if (x >= 0 && x <= static_cast<double>(W - 1)) {
              const double x0 = std::floor(x), t = x - x0;
              const int64_t i0 = static_cast<int64_t>(x0), i1 = std::min(i0 + 1, W - 1);
              v = (1 - t) * r[h * W + i0] + t * r[h * W + i1];
            }
            orr[h * W + w] = static_cast<float>(v);
          }
      }
  return out;
}

}  // namespace snvc::ops
