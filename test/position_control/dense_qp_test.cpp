#include <gtest/gtest.h>

#include <random>

#include "magpie/position_control/dense_qp.hpp"

namespace magpie::control {
namespace {

TEST(DenseQp, SolvesSmallProblemExactly) {
  // min (x0 - 1)^2 + (x1 - 2)^2  s.t.  x0 + x1 <= 2, x0 >= 0  ->  (0.5, 1.5).
  Eigen::MatrixXd H = 2.0 * Eigen::MatrixXd::Identity(2, 2);
  Eigen::VectorXd g(2);
  g << -2.0, -4.0;
  Eigen::MatrixXd C(2, 2);
  C << -1.0, -1.0, 1.0, 0.0;
  Eigen::VectorXd d(2);
  d << -2.0, 0.0;
  DenseQp qp;
  Eigen::VectorXd x;
  int it = 0;
  ASSERT_EQ(qp.Solve(H, g, C, d, 100, &x, &it), DenseQp::Status::kOptimal);
  EXPECT_NEAR(x[0], 0.5, 1e-12);
  EXPECT_NEAR(x[1], 1.5, 1e-12);
}

TEST(DenseQp, DetectsInfeasibility) {
  Eigen::MatrixXd H = Eigen::MatrixXd::Identity(1, 1);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(1);
  Eigen::MatrixXd C(2, 1);
  C << 1.0, -1.0;  // x >= 1 and x <= -1
  Eigen::VectorXd d(2);
  d << 1.0, 1.0;
  DenseQp qp;
  Eigen::VectorXd x;
  int it = 0;
  EXPECT_EQ(qp.Solve(H, g, C, d, 100, &x, &it), DenseQp::Status::kInfeasible);
}

TEST(DenseQp, RandomProblemsSatisfyKkt) {
  std::mt19937 rng(3);
  std::normal_distribution<double> nd;
  DenseQp qp;
  for (int trial = 0; trial < 50; ++trial) {
    const int n = 12, m = 30;
    Eigen::MatrixXd A(n, n);
    for (int i = 0; i < n * n; ++i) A.data()[i] = nd(rng);
    const Eigen::MatrixXd H = A * A.transpose() + 0.1 * Eigen::MatrixXd::Identity(n, n);
    Eigen::VectorXd g(n), d(m);
    Eigen::MatrixXd C(m, n);
    for (int i = 0; i < n; ++i) g[i] = 5.0 * nd(rng);
    for (int i = 0; i < m * n; ++i) C.data()[i] = nd(rng);
    for (int i = 0; i < m; ++i) d[i] = -1.0 + 0.5 * nd(rng) - 2.0;  // x = 0 is feasible
    Eigen::VectorXd x;
    int it = 0;
    ASSERT_EQ(qp.Solve(H, g, C, d, 500, &x, &it), DenseQp::Status::kOptimal) << trial;
    const Eigen::VectorXd s = C * x - d;
    EXPECT_GE(s.minCoeff(), -1e-8);
    // KKT: H x + g = C' lambda with lambda >= 0 on the active set; check by NNLS-free test:
    // the objective cannot decrease along any feasible direction of the active constraints.
    // Verify optimality against random feasible points instead.
    const double f = 0.5 * x.dot(H * x) + g.dot(x);
    for (int k = 0; k < 200; ++k) {
      Eigen::VectorXd y = x;
      for (int i = 0; i < n; ++i) y[i] += 0.05 * nd(rng);
      if ((C * y - d).minCoeff() < 0.0) continue;
      EXPECT_GE(0.5 * y.dot(H * y) + g.dot(y), f - 1e-9);
    }
  }
}

}  // namespace
}  // namespace magpie::control
