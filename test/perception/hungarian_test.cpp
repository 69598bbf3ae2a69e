#include "magpie/perception/hungarian.hpp"

#include <algorithm>
#include <functional>
#include <limits>
#include <numeric>
#include <random>

#include <gtest/gtest.h>

namespace magpie::perception {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Brute force over all injective maps of the smaller side: min total cost with min(n,m) pairs,
// preferring more finite pairs (forbidden pairs count as unassigned but are avoided first).
double BruteForceFull(const Eigen::MatrixXd& c, int* finite_pairs) {
  const int n = static_cast<int>(c.rows()), m = static_cast<int>(c.cols());
  double best = kInf;
  int best_pairs = -1;
  std::vector<int> cols(m);
  std::iota(cols.begin(), cols.end(), 0);
  // Enumerate injective row->col maps via permutations of columns (rows <= cols) or rows.
  const bool wide = n <= m;
  const int k = wide ? n : m;
  std::vector<int> idx(wide ? m : n);
  std::iota(idx.begin(), idx.end(), 0);
  std::sort(idx.begin(), idx.end());
  do {
    double total = 0.0;
    int pairs = 0;
    for (int i = 0; i < k; ++i) {
      const double v = wide ? c(i, idx[i]) : c(idx[i], i);
      if (std::isfinite(v)) {
        total += v;
        ++pairs;
      }
    }
    if (pairs > best_pairs || (pairs == best_pairs && total < best - 1e-12)) {
      best_pairs = pairs;
      best = total;
    }
  } while (std::next_permutation(idx.begin(), idx.end()));
  *finite_pairs = best_pairs;
  return best;
}

// Brute force of the gated objective over all partial matchings.
double BruteForceGated(const Eigen::MatrixXd& c, double max_cost) {
  const int n = static_cast<int>(c.rows()), m = static_cast<int>(c.cols());
  std::vector<char> used(m, 0);
  double best = kInf;
  std::function<void(int, double, int)> rec = [&](int i, double total, int assigned) {
    if (i == n) {
      best = std::min(best, total + 0.5 * max_cost * (n + m - 2 * assigned));
      return;
    }
    rec(i + 1, total, assigned);  // row i unassigned
    for (int j = 0; j < m; ++j) {
      if (used[j] || !std::isfinite(c(i, j)) || c(i, j) > max_cost) continue;
      used[j] = 1;
      rec(i + 1, total + c(i, j), assigned + 1);
      used[j] = 0;
    }
  };
  rec(0, 0.0, 0);
  return best;
}

TEST(Hungarian, MatchesBruteForceOnRandomRectangularMatrices) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> size(1, 6);
  std::uniform_real_distribution<double> value(-5.0, 20.0), chance(0.0, 1.0);
  for (int trial = 0; trial < 400; ++trial) {
    const int n = size(rng), m = size(rng);
    Eigen::MatrixXd c(n, m);
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < m; ++j) c(i, j) = chance(rng) < 0.15 ? kInf : value(rng);
    }
    double total = 0.0;
    const std::vector<int> a = SolveAssignment(c, &total);
    ASSERT_EQ(static_cast<int>(a.size()), n);
    std::vector<char> used(m, 0);
    int pairs = 0;
    double check = 0.0;
    for (int i = 0; i < n; ++i) {
      if (a[i] < 0) continue;
      ASSERT_LT(a[i], m);
      ASSERT_FALSE(used[a[i]]) << "column used twice";
      used[a[i]] = 1;
      ASSERT_TRUE(std::isfinite(c(i, a[i])));
      check += c(i, a[i]);
      ++pairs;
    }
    EXPECT_NEAR(check, total, 1e-9);
    int bf_pairs = 0;
    const double bf = BruteForceFull(c, &bf_pairs);
    EXPECT_EQ(pairs, bf_pairs) << "trial " << trial;
    EXPECT_NEAR(total, bf, 1e-9) << "trial " << trial << "\n" << c;
  }
}

TEST(Hungarian, GatedMatchesBruteForce) {
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> size(0, 5);
  std::uniform_real_distribution<double> value(0.0, 10.0), chance(0.0, 1.0);
  for (int trial = 0; trial < 400; ++trial) {
    const int n = size(rng), m = size(rng);
    Eigen::MatrixXd c(n, m);
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < m; ++j) c(i, j) = chance(rng) < 0.1 ? kInf : value(rng);
    }
    const double gate = 4.0;
    double objective = 0.0;
    const std::vector<int> a = SolveGatedAssignment(c, gate, &objective);
    std::vector<char> used(m, 0);
    for (int i = 0; i < n; ++i) {
      if (a[i] < 0) continue;
      ASSERT_LE(c(i, a[i]), gate);
      ASSERT_FALSE(used[a[i]]);
      used[a[i]] = 1;
    }
    EXPECT_NEAR(objective, BruteForceGated(c, gate), 1e-9) << "trial " << trial << "\n" << c;
  }
}

TEST(Hungarian, KnownSmallCases) {
  Eigen::MatrixXd c(3, 3);
  c << 4, 1, 3, 2, 0, 5, 3, 2, 2;
  double total = 0;
  const std::vector<int> a = SolveAssignment(c, &total);
  EXPECT_DOUBLE_EQ(total, 5.0);  // (0,1) (1,0) (2,2)
  EXPECT_EQ(a, (std::vector<int>{1, 0, 2}));
  // Gating leaves the far pair unassigned.
  Eigen::MatrixXd g(2, 2);
  g << 0.5, kInf, kInf, 9.0;
  const std::vector<int> b = SolveGatedAssignment(g, 4.0);
  EXPECT_EQ(b, (std::vector<int>{0, -1}));
  EXPECT_TRUE(SolveGatedAssignment(Eigen::MatrixXd(0, 3), 1.0).empty());
  EXPECT_EQ(SolveGatedAssignment(Eigen::MatrixXd::Zero(2, 0), 1.0), (std::vector<int>{-1, -1}));
}

}  // namespace
}  // namespace magpie::perception
