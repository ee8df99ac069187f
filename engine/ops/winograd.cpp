#include "snvc/ops/winograd.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <string>

#include "snvc/error.hpp"

namespace snvc::ops {

Winograd1D winograd_1d(int m, int r) {
  static const double kPoints[] = {0.0, 1.0, -1.0, 2.0, -2.0, 0.5, -0.5, 1.5, -1.5};
  const int alpha = m + r - 1;
  if (m < 1 || r < 2 || alpha > 10)
    throw Error("winograd: F(" + std::to_string(m) + ", " + std::to_string(r) + ") is not supported (m >= 1, r >= 2, m + r - 1 <= 10)");
  Winograd1D w;
  w.m = m, w.r = r, w.alpha = alpha;
  w.at.assign(static_cast<size_t>(m) * alpha, 0.0);
  w.g.assign(static_cast<size_t>(alpha) * r, 0.0);
  // Finite points j: AT[i][j] = p_j^i, G[j][k] = p_j^k / prod_{l != j}(p_j - p_l); the point at infinity (the
  // last column / row) carries the top coefficients: AT[m-1][alpha-1] = 1, G[alpha-1][r-1] = 1.
  for (int j = 0; j + 1 < alpha; ++j) {
    const double p = kPoints[j];
    double f = 1.0;
    for (int l = 0; l + 1 < alpha; ++l)
      if (l != j) f *= p - kPoints[l];
    for (int i = 0; i < m; ++i) w.at[static_cast<size_t>(i) * alpha + j] = std::pow(p, i);
    for (int k = 0; k < r; ++k) w.g[static_cast<size_t>(j) * r + k] = std::pow(p, k) / f;
  }
  w.at[static_cast<size_t>(m - 1) * alpha + alpha - 1] = 1.0;
  w.g[static_cast<size_t>(alpha - 1) * r + r - 1] = 1.0;
  // BT is what makes the identity hold for every g and d: sum_j AT[i][j] G[j][k] BT[j][l] = [l == i + k]. Solved
  // column by column (m*r equations in alpha unknowns, consistent for distinct points), then checked.
  Eigen::MatrixXd P(m * r, alpha);
  for (int i = 0; i < m; ++i)
    for (int k = 0; k < r; ++k)
      for (int j = 0; j < alpha; ++j)
        P(i * r + k, j) = w.at[static_cast<size_t>(i) * alpha + j] * w.g[static_cast<size_t>(j) * r + k];
  const auto qr = P.colPivHouseholderQr();
  w.bt.assign(static_cast<size_t>(alpha) * alpha, 0.0);
  double worst = 0.0;
  for (int l = 0; l < alpha; ++l) {
    Eigen::VectorXd e = Eigen::VectorXd::Zero(m * r);
    for (int i = 0; i < m; ++i)
      for (int k = 0; k < r; ++k) e(i * r + k) = (i + k == l) ? 1.0 : 0.0;
    const Eigen::VectorXd x = qr.solve(e);
    worst = std::max(worst, (P * x - e).cwiseAbs().maxCoeff());
    for (int j = 0; j < alpha; ++j) w.bt[static_cast<size_t>(j) * alpha + l] = x(j);
  }
  if (!(worst < 1e-9))
    throw Error("winograd: F(" + std::to_string(m) + ", " + std::to_string(r) + ") transform check failed (" +
                std::to_string(worst) + ")");
  return w;
}

}  // namespace snvc::ops
