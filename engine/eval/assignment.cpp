#include "snvc/eval/assignment.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "snvc/error.hpp"

namespace snvc::eval {

namespace {

// Shortest augmenting paths with potentials (Kuhn-Munkres in O(n^2 m)) for n <= m: a[1..n][1..m], 1-based.
std::vector<int> solve(const std::vector<std::vector<double>>& a, int n, int m) {
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> u(static_cast<size_t>(n) + 1, 0), v(static_cast<size_t>(m) + 1, 0);
  std::vector<int> p(static_cast<size_t>(m) + 1, 0), way(static_cast<size_t>(m) + 1, 0);
  for (int i = 1; i <= n; ++i) {
    p[0] = i;
    int j0 = 0;
    std::vector<double> minv(static_cast<size_t>(m) + 1, inf);
    std::vector<char> used(static_cast<size_t>(m) + 1, 0);
    do {
      used[static_cast<size_t>(j0)] = 1;
      const int i0 = p[static_cast<size_t>(j0)];
      double delta = inf;
      int j1 = 0;
      for (int j = 1; j <= m; ++j)
        if (!used[static_cast<size_t>(j)]) {
          const double cur = a[static_cast<size_t>(i0)][static_cast<size_t>(j)] - u[static_cast<size_t>(i0)] -
                             v[static_cast<size_t>(j)];
          if (cur < minv[static_cast<size_t>(j)]) minv[static_cast<size_t>(j)] = cur, way[static_cast<size_t>(j)] = j0;
          if (minv[static_cast<size_t>(j)] < delta) delta = minv[static_cast<size_t>(j)], j1 = j;
        }
      for (int j = 0; j <= m; ++j)
        if (used[static_cast<size_t>(j)]) {
          u[static_cast<size_t>(p[static_cast<size_t>(j)])] += delta;
          v[static_cast<size_t>(j)] -= delta;
        } else {
          minv[static_cast<size_t>(j)] -= delta;
        }
      j0 = j1;
    } while (p[static_cast<size_t>(j0)] != 0);
    do {
      const int j1 = way[static_cast<size_t>(j0)];
      p[static_cast<size_t>(j0)] = p[static_cast<size_t>(j1)];
      j0 = j1;
    } while (j0);
  }
  return p;  // p[j] = the row assigned to column j (0: none)
}

}  // namespace

std::vector<std::pair<int, int>> min_cost_assignment(const std::vector<std::vector<double>>& cost) {
  const int rows = static_cast<int>(cost.size());
  const int cols = rows ? static_cast<int>(cost[0].size()) : 0;
  for (const auto& r : cost) {
    if (static_cast<int>(r.size()) != cols) throw Error("min_cost_assignment: rows of different lengths");
    for (double c : r)
      if (!std::isfinite(c)) throw Error("min_cost_assignment: a cost is not finite");
  }
  std::vector<std::pair<int, int>> out;
  if (rows == 0 || cols == 0) return out;
  const bool flip = rows > cols;  // the solver wants rows <= columns
  const int n = flip ? cols : rows, m = flip ? rows : cols;
  std::vector<std::vector<double>> a(static_cast<size_t>(n) + 1, std::vector<double>(static_cast<size_t>(m) + 1, 0));
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j)
      a[static_cast<size_t>(i) + 1][static_cast<size_t>(j) + 1] =
          flip ? cost[static_cast<size_t>(j)][static_cast<size_t>(i)] : cost[static_cast<size_t>(i)][static_cast<size_t>(j)];
  const std::vector<int> p = solve(a, n, m);
  for (int j = 1; j <= m; ++j)
    if (p[static_cast<size_t>(j)] != 0) {
      const int i = p[static_cast<size_t>(j)] - 1, c = j - 1;
      out.emplace_back(flip ? c : i, flip ? i : c);
    }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace snvc::eval
