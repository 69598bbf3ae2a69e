// Optimal assignment (Kuhn 1955, "The Hungarian method"), the paper's step 7 association.
// Own O(n^2 m) implementation with potentials (shortest augmenting paths); rectangular matrices.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace magpie::perception {

// Classic rectangular assignment: with n rows and m columns, assigns min(n, m) pairs with the
// minimum total cost. Entries that are +inf (or NaN) are forbidden. Returns row -> column
// (-1 where a row is unassigned, or where only a forbidden pair was left for it).
std::vector<int> SolveAssignment(const Eigen::MatrixXd& cost, double* total_cost = nullptr);

// Gated assignment: pairs with cost > max_cost (or non-finite) are forbidden, and any row or
// column may stay unassigned at a price of max_cost / 2 each. Minimises
//   sum over assigned pairs of cost(i, j) + max_cost / 2 * (#unassigned rows + #unassigned cols),
// so a pair is made only if it beats leaving both free (cost < max_cost). Solved exactly as a
// square (n + m) assignment with dummy rows/columns. max_cost must be finite and > 0.
std::vector<int> SolveGatedAssignment(const Eigen::MatrixXd& cost, double max_cost,
                                      double* objective = nullptr);

}  // namespace magpie::perception
