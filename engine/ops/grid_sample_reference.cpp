// CPU reference for ops/grid_sample: PyTorch's bilinear / zeros-padding formulas, evaluated in double.
#include <cmath>

#include "snvc/error.hpp"
#include "snvc/ops/grid_sample.hpp"

namespace snvc::ops {

std::vector<float> grid_sample_reference(const std::vector<float>& feat, const vk::Shape& fs,
                                         const std::vector<float>& grid, bool align_corners) {
  if (fs.size() != 4 || static_cast<int64_t>(feat.size()) != vk::numel(fs))
    throw Error("grid_sample_reference: feature map must be [N, C, H, W]");
  const int64_t N = fs[0], C = fs[1], H = fs[2], W = fs[3];
  const int64_t P = static_cast<int64_t>(grid.size()) / (N * 2);
  if (P * N * 2 != static_cast<int64_t>(grid.size()))
    throw Error("grid_sample_reference: grid size mismatch");
  std::vector<float> out(static_cast<size_t>(N * C * P));
  for (int64_t n = 0; n < N; ++n)
    for (int64_t p = 0; p < P; ++p) {
      const double gx = grid[(n * P + p) * 2], gy = grid[(n * P + p) * 2 + 1];
      const double ix = align_corners ? (gx + 1) / 2 * (W - 1) : ((gx + 1) * W - 1) / 2;
      const double iy = align_corners ? (gy + 1) / 2 * (H - 1) : ((gy + 1) * H - 1) / 2;
      const double x0 = std::floor(ix), y0 = std::floor(iy);
      const double wx[2] = {x0 + 1 - ix, ix - x0}, wy[2] = {y0 + 1 - iy, iy - y0};
      for (int64_t c = 0; c < C; ++c) {
        double acc = 0;
        for (int dy = 0; dy < 2; ++dy)
          for (int dx = 0; dx < 2; ++dx) {
            const double xi = x0 + dx, yi = y0 + dy;
            if (xi < 0 || xi > W - 1 || yi < 0 || yi > H - 1) continue;
            acc += wx[dx] * wy[dy] *
                   feat[((n * C + c) * H + static_cast<int64_t>(yi)) * W + static_cast<int64_t>(xi)];
          }
        out[(n * C + c) * P + p] = static_cast<float>(acc);
      }
    }
  return out;
}

}  // namespace snvc::ops
