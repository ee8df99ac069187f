// CPU reference for ops/grid_sample_3d: PyTorch's trilinear / zeros-padding formulas, evaluated in double.
#include <cmath>

#include "snvc/error.hpp"
#include "snvc/ops/grid_sample_3d.hpp"

namespace snvc::ops {

std::vector<float> grid_sample_3d_reference(const std::vector<float>& vol, const vk::Shape& vs,
                                            const std::vector<float>& grid, bool align_corners) {
  if (vs.size() != 5 || static_cast<int64_t>(vol.size()) != vk::numel(vs))
    throw Error("grid_sample_3d_reference: volume must be [N, C, D, H, W]");
  const int64_t N = vs[0], C = vs[1], D = vs[2], H = vs[3], W = vs[4];
  const int64_t P = static_cast<int64_t>(grid.size()) / (N * 3);
  if (P * N * 3 != static_cast<int64_t>(grid.size()))
    throw Error("grid_sample_3d_reference: grid size mismatch");
  auto unnorm = [&](double g, int64_t n) {
    return align_corners ? (g + 1) / 2 * (n - 1) : ((g + 1) * n - 1) / 2;
  };
  std::vector<float> out(static_cast<size_t>(N * C * P));
  for (int64_t n = 0; n < N; ++n)
    for (int64_t p = 0; p < P; ++p) {
      const float* g = &grid[static_cast<size_t>((n * P + p) * 3)];
      const double ix = unnorm(g[0], W), iy = unnorm(g[1], H), iz = unnorm(g[2], D);
      const double x0 = std::floor(ix), y0 = std::floor(iy), z0 = std::floor(iz);
      const double wx[2] = {x0 + 1 - ix, ix - x0}, wy[2] = {y0 + 1 - iy, iy - y0},
                   wz[2] = {z0 + 1 - iz, iz - z0};
      for (int64_t c = 0; c < C; ++c) {
        const float* v = &vol[static_cast<size_t>((n * C + c) * D * H * W)];
        double acc = 0;
        for (int dz = 0; dz < 2; ++dz)
          for (int dy = 0; dy < 2; ++dy)
            for (int dx = 0; dx < 2; ++dx) {
              const double xi = x0 + dx, yi = y0 + dy, zi = z0 + dz;
              if (!(xi >= 0 && xi <= W - 1 && yi >= 0 && yi <= H - 1 && zi >= 0 && zi <= D - 1)) continue;
              acc +=
                  wx[dx] * wy[dy] * wz[dz] *
                  v[(static_cast<int64_t>(zi) * H + static_cast<int64_t>(yi)) * W + static_cast<int64_t>(xi)];
            }
        out[static_cast<size_t>((n * C + c) * P + p)] = static_cast<float>(acc);
      }
    }
  return out;
}

}  // namespace snvc::ops
