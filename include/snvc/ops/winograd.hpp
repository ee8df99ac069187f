// One-dimensional Winograd minimal filtering F(m, r) (Lavin & Gray 2016; Toom-Cook with the point at infinity):
// m outputs of an r-tap correlation from alpha = m + r - 1 inputs with alpha multiplications,
//   y = AT * ((G * g) .* (BT * d)),   y[i] = sum_k g[k] * d[i + k]   (i < m, k < r),
// which is what a forward conv computes along one axis (conv_winograd.cpp applies it along x).
#pragma once
#include <vector>

namespace snvc::ops {

struct Winograd1D {
  int m = 0, r = 0, alpha = 0;
  std::vector<double> at;  // m x alpha, row-major
  std::vector<double> g;   // alpha x r
  std::vector<double> bt;  // alpha x alpha
};

// The interpolation points: 0, 1, -1, 2, -2, 1/2, -1/2, 3/2, -3/2 (the first alpha - 1 of them) and infinity;
// alpha up to 10. Among the 9th/10th points tried (3, 1/3, 3/2) 3/2 gave the smallest fp32 error for F(4, 7).
// Throws snvc::Error for m < 1, r < 2 or alpha > 10.
Winograd1D winograd_1d(int m, int r);

}  // namespace snvc::ops
