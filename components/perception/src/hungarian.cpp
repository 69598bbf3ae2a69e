#include "magpie/perception/hungarian.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace magpie::perception {
namespace {

// Rows <= columns. a is finite. Returns row -> column, every row assigned.
std::vector<int> SolveWide(const Eigen::MatrixXd& a) {
  const int n = static_cast<int>(a.rows()), m = static_cast<int>(a.cols());
  constexpr double kInf = std::numeric_limits<double>::infinity();
  // 1-based potentials u (rows), v (columns); p[j] = row matched to column j (0 = none).
  std::vector<double> u(n + 1, 0.0), v(m + 1, 0.0), minv(m + 1);
  std::vector<int> p(m + 1, 0), way(m + 1, 0);
  std::vector<char> used(m + 1);
  for (int i = 1; i <= n; ++i) {
    p[0] = i;
    int j0 = 0;
    std::fill(minv.begin(), minv.end(), kInf);
    std::fill(used.begin(), used.end(), 0);
    do {
      used[j0] = 1;
      const int i0 = p[j0];
      double delta = kInf;
      int j1 = 0;
      for (int j = 1; j <= m; ++j) {
        if (used[j]) continue;
        const double cur = a(i0 - 1, j - 1) - u[i0] - v[j];
        if (cur < minv[j]) {
          minv[j] = cur;
          way[j] = j0;
        }
        if (minv[j] < delta) {
          delta = minv[j];
          j1 = j;
        }
      }
      for (int j = 0; j <= m; ++j) {
        if (used[j]) {
          u[p[j]] += delta;
          v[j] -= delta;
        } else {
          minv[j] -= delta;
        }
      }
      j0 = j1;
    } while (p[j0] != 0);
    do {  // augment along the alternating path
      const int j1 = way[j0];
      p[j0] = p[j1];
      j0 = j1;
    } while (j0 != 0);
  }
  std::vector<int> row_to_col(n, -1);
  for (int j = 1; j <= m; ++j) {
    if (p[j] != 0) row_to_col[p[j] - 1] = j - 1;
  }
  return row_to_col;
}

}  // namespace

std::vector<int> SolveAssignment(const Eigen::MatrixXd& cost, double* total_cost) {
  const int n = static_cast<int>(cost.rows()), m = static_cast<int>(cost.cols());
  if (total_cost != nullptr) *total_cost = 0.0;
  std::vector<int> result(n, -1);
  if (n == 0 || m == 0) return result;
  // Forbidden entries get a cost larger than any sum of allowed ones, so they are used only
  // when unavoidable, and are then reported as unassigned.
  double max_abs = 0.0;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < m; ++j) {
      if (std::isfinite(cost(i, j))) max_abs = std::max(max_abs, std::abs(cost(i, j)));
    }
  }
  const double big = (max_abs + 1.0) * (std::max(n, m) + 1) * 2.0;
  Eigen::MatrixXd a(n, m);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < m; ++j) a(i, j) = std::isfinite(cost(i, j)) ? cost(i, j) : big;
  }
  if (n <= m) {
    result = SolveWide(a);
  } else {
    const std::vector<int> col_to_row = SolveWide(a.transpose());
    for (int j = 0; j < m; ++j) result[col_to_row[j]] = j;
  }
  for (int i = 0; i < n; ++i) {
    if (result[i] >= 0 && !std::isfinite(cost(i, result[i]))) result[i] = -1;
    if (result[i] >= 0 && total_cost != nullptr) *total_cost += cost(i, result[i]);
  }
  return result;
}

std::vector<int> SolveGatedAssignment(const Eigen::MatrixXd& cost, double max_cost,
                                      double* objective) {
  const int n = static_cast<int>(cost.rows()), m = static_cast<int>(cost.cols());
  std::vector<int> result(n, -1);
  if (objective != nullptr) *objective = 0.0;
  if (!(max_cost > 0.0) || !std::isfinite(max_cost)) return result;
  if (n == 0 || m == 0) {
    if (objective != nullptr) *objective = 0.5 * max_cost * (n + m);
    return result;
  }
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const double half = 0.5 * max_cost;
  // [ C (n x m)        diag(half) (n x n) ]
  // [ diag(half) (m x m)   0 (m x n)       ]
  Eigen::MatrixXd a = Eigen::MatrixXd::Constant(n + m, m + n, kInf);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < m; ++j) {
      const double c = cost(i, j);
      if (std::isfinite(c) && c <= max_cost) a(i, j) = c;
    }
    a(i, m + i) = half;
  }
  for (int j = 0; j < m; ++j) a(n + j, j) = half;
  a.bottomRightCorner(m, n).setZero();
  const std::vector<int> full = SolveAssignment(a);
  double total = 0.0;
  int assigned = 0;
  for (int i = 0; i < n; ++i) {
    if (full[i] >= 0 && full[i] < m) {
      result[i] = full[i];
      total += cost(i, full[i]);
      ++assigned;
    }
  }
  if (objective != nullptr) *objective = total + half * (n + m - 2 * assigned);
  return result;
}

}  // namespace magpie::perception
