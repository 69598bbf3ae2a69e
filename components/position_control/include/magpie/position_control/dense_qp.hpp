// Dense strictly convex QP with general inequality constraints, Goldfarb-Idnani dual active-set
// method (Goldfarb & Idnani 1983, in the numerically stable form of QuadProg):
//   min 0.5 x'Hx + g'x   s.t.   C x >= d   (C: m x n, H > 0).
// Starts from the unconstrained minimum and adds the most violated constraint each iteration,
// keeping a QR-like factorisation (J = L^-T Q, R) updated by Givens rotations, so one iteration
// costs O(n^2). Detects infeasibility. Buffers are sized once per problem size.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace magpie::control {

class DenseQp {
 public:
  enum class Status { kOptimal, kInfeasible, kNotConvex, kMaxIterations };

  // x: the solution (on kOptimal). iterations: active-set changes.
  Status Solve(const Eigen::MatrixXd& H, const Eigen::VectorXd& g, const Eigen::MatrixXd& C,
               const Eigen::VectorXd& d, int max_iterations, Eigen::VectorXd* x,
               int* iterations);

 private:
  bool AddConstraint(int n);
  void DeleteConstraint(int n, int l);

  Eigen::MatrixXd L_, J_, R_;
  Eigen::VectorXd dvec_, z_, r_, u_, s_;
  std::vector<int> active_;
  int iq_ = 0;
  double r_norm_ = 1.0;
};

}  // namespace magpie::control
