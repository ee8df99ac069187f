// The linear assignment problem (the Hungarian algorithm), as scipy.optimize.linear_sum_assignment solves it: a
// rectangular cost matrix, min(rows, cols) pairs, each row and column used at most once, total cost minimal.
#pragma once
#include <utility>
#include <vector>

namespace snvc::eval {

// cost[r][c], every row of the same length. Returns the (row, col) pairs ordered by row. Costs must be finite.
std::vector<std::pair<int, int>> min_cost_assignment(const std::vector<std::vector<double>>& cost);

}  // namespace snvc::eval
