// Nonlinear MPC for position control, solved by a real-time-iteration Gauss-Newton SQP:
// condensed single shooting with analytic Jacobians of the discrete model (model.hpp), an
// O(N^2) backward-recursion condensing (H_ij = B_i' P_{i+1} G_{i+1,j}), and a dense
// box-constrained QP on the inputs solved by projected Newton (Bertsekas' epsilon-active set,
// Armijo search along the projection arc). Input bounds are hard.
//
// Agent obstacles: one separating plane per obstacle, normal n from the obstacle to us now
// (optionally rotated to pass on the right), the obstacle moving with constant velocity over the
// horizon; the constraint n'(p_k - o_k) >= distance at every node implies |p_k - o_k| >=
// distance. (Per-node normals fail head-on: an obstacle predicted to pass through us flips the
// normal at later nodes, which then pull us through it.) With hard_obstacle_constraints the
// linearised constraints join the input bounds in a general dense QP (DenseQp, Goldfarb-Idnani)
// and are hard; when that QP is infeasible the tick falls back to soft constraints through an
// augmented Lagrangian: a steep quadratic penalty plus a multiplier per obstacle and node that is
// warm-started across ticks, so they are soft in transients and exact once the closed loop
// settles against them.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "magpie/position_control/dense_qp.hpp"
#include "magpie/position_control/model.hpp"

namespace magpie::control {

struct NmpcOptions {
  int horizon_nodes = 20;   // N, number of control intervals, [15, 40]
  double node_dt_s = 0.1;   // interval length, (0.02, 0.5] s; N * node_dt_s must be >= 1.5 s
  Eigen::Vector3d q_position{12.0, 12.0, 20.0};  // stage weight on p - p_ref, 1/m^2, >= 0
  Eigen::Vector3d q_velocity{4.0, 4.0, 6.0};      // on v - v_ref, (s/m)^2, >= 0
  Eigen::Vector2d q_attitude{1.0, 1.0};           // on roll/pitch - equilibrium, 1/rad^2, >= 0
  Eigen::Vector3d r_input{20.0, 20.0, 0.5};       // on u - u_equilibrium: 1/rad^2, 1/rad^2,
                                                  // 1/(m/s^2)^2; all > 0 (keeps H definite)
  Eigen::Vector3d r_input_rate{10.0, 10.0, 0.2};  // on u_k - u_{k-1} (k=0: last command), >= 0
  double terminal_weight_factor = 4.0;  // multiplies q_* at the last node, [1, 100]
  double max_tilt_rad = 0.6;            // box bound on |roll_ref| and |pitch_ref|, (0, 1.2]
  double min_thrust_n = 2.0;            // collective thrust bounds, N, 0 <= min < max
  double max_thrust_n = 30.0;
  int sqp_iterations = 1;       // Gauss-Newton iterations per tick (1 = RTI), [1, 10]
  int max_qp_iterations = 30;   // box-QP projected Newton iterations, [1, 200]
  double obstacle_penalty = 500.0;   // augmented-Lagrangian rho, 1/m^2, (0, 1e6]
  double max_multiplier = 5000.0;    // cap on each multiplier, 1/m, (0, 1e7]
  // Obstacles approaching faster than pass_right_speed_mps get their constraint normal rotated
  // up to pass_right_angle_rad about +z (every agent deflects to its right, which breaks the
  // symmetric head-on deadlock); a unit normal keeps the linearised constraint conservative.
  double pass_right_angle_rad = 0.35;  // [0, 0.8]
  double pass_right_speed_mps = 1.0;   // closing speed for the full angle, (0, 20]
  // Vertical scale of the keep-out shape: distance = |(dx, dy, s dz)|. 1 = sphere of radius
  // distance_m, 0 = infinite vertical cylinder (never dives under/over to avoid), [0, 1].
  double obstacle_vertical_scale = 1.0;
  // Obstacle constraints as hard linear constraints of the QP (Goldfarb-Idnani dual active set)
  // when that QP is feasible; otherwise (and when false) soft through the augmented Lagrangian.
  bool hard_obstacle_constraints = true;

  std::string Validate() const;
  bool IsValid() const { return Validate().empty(); }
};

// One obstacle for the NMPC: constant-velocity prediction p(t) = p_W + v_W * (t + age_s), t the
// time from now; the NMPC keeps at least distance_m to it at every node.
struct NmpcObstacle {
  uint32_t id = 0;
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_W = Eigen::Vector3d::Zero();
  double age_s = 0.0;
  double distance_m = 1.0;
};

struct NmpcResult {
  bool ok = false;          // finite solution
  InputVector u0 = InputVector::Zero();  // [roll_ref rad, pitch_ref rad, T m/s^2]
  int qp_iterations = 0;
  bool hard_constraints = false;  // obstacles were hard constraints in the last QP
  double cost = 0.0;
  double min_distance_m = 0.0;  // predicted, over nodes and obstacles (inf without obstacles)
};

class Nmpc {
 public:
  Nmpc(const NmpcOptions& options, const ModelParams& params);

  const NmpcOptions& options() const { return options_; }
  const ModelParams& params() const { return params_; }
  int horizon_nodes() const { return n_; }

  // Forget the warm start and the multipliers.
  void Reset();

  // One tick. x0: measured state; yaw: held over the horizon; f_mps2: external specific force;
  // p_ref/v_ref: 3 x (N+1) references at nodes 0..N (node k at k * node_dt_s from now);
  // u_prev: the command applied since the last tick (input-rate cost); elapsed_s: time since the
  // last Solve (warm-start shift). Returns false (and result->ok = false) on a non-finite or
  // failed solve; the warm start is then dropped.
  bool Solve(const StateVector& x0, double yaw, const Eigen::Vector3d& f_mps2,
             const Eigen::Matrix3Xd& p_ref, const Eigen::Matrix3Xd& v_ref,
             const std::vector<NmpcObstacle>& obstacles, const InputVector& u_prev,
             double elapsed_s, NmpcResult* result);

  // Predicted states at nodes 0..N and inputs 0..N-1 of the last successful solve.
  const std::vector<StateVector>& predicted_states() const { return x_; }
  const std::vector<InputVector>& predicted_inputs() const { return u_; }

  // Fault injection for tests: the next `ticks` solves report failure.
  void InjectFailures(int ticks) { inject_failures_ = ticks; }

 private:
  struct Multipliers {
    uint32_t id = 0;
    std::vector<double> lambda;  // per node 1..N (index k-1)
    bool seen = false;
  };

  void Rollout(const StateVector& x0, double yaw, const Eigen::Vector3d& f, bool jacobians);
  void ClampInputs();
  Multipliers& MultipliersFor(uint32_t id);
  // Linearised constraint at node k for obstacle j: normal n (unit) and required distance.
  // The constraint is h = distance_m - n'S(p - o) <= 0, S = diag(1, 1, s); *grad = -S n.
  void ConstraintAt(const NmpcObstacle& ob, size_t j, int k, Eigen::Vector3d* grad,
                    double* h) const;
  Eigen::Vector3d NormalAt(const NmpcObstacle& ob, int k) const;
  void ComputeNormals(const std::vector<NmpcObstacle>& obstacles);
  bool SolveBoxQp(int* iterations);
  bool SolveHardQp(const std::vector<NmpcObstacle>& obstacles, int* iterations);

  NmpcOptions options_;
  ModelParams params_;
  int n_ = 0;
  int nv_ = 0;  // 3N decision variables

  bool warm_ = false;
  std::vector<StateVector> x_;   // N+1
  std::vector<InputVector> u_;   // N
  std::vector<InputVector> u_eq_;  // N equilibrium inputs
  std::vector<Eigen::Vector2d> att_eq_;  // N+1 equilibrium roll/pitch
  std::vector<StateMatrix> A_;   // N
  std::vector<InputMatrix> B_;   // N
  std::vector<InputMatrix> G_;   // N*N, G_[k*N + j] = d x_{k+1} / d u_j (j <= k)
  std::vector<StateMatrix> Q_;   // N+1
  std::vector<StateVector> q_;   // N+1
  std::vector<StateMatrix> P_;   // N+1
  std::vector<StateVector> s_;   // N+1
  std::vector<Multipliers> multipliers_;
  std::vector<Eigen::Vector3d> obstacle_normals_;  // scratch

  // QP: min 0.5 d'Hd + g'd, lo <= d <= hi.
  Eigen::MatrixXd H_;
  Eigen::VectorXd g_, lo_, hi_, d_, grad_, step_, trial_, rhs_;
  Eigen::MatrixXd Hff_;
  std::vector<int> free_;
  DenseQp dense_qp_;
  Eigen::MatrixXd C_;
  Eigen::VectorXd cd_;
  Eigen::VectorXd input_lo_, input_hi_;  // per variable bounds on u

  int inject_failures_ = 0;
};

}  // namespace magpie::control
