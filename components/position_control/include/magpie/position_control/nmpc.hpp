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
//
// Static constraints (the ground and the surveyed obstacles, NmpcStatic): the ground is a floor
// on z at every node; each obstacle box gives, per node, the half-space through the box point
// nearest to that node's predicted position, normal towards it: n'(p_k - q_k) >= clearance
// (the box is convex, so the plane separates it, and the half-space keeps the clearance from the
// whole box). Unlike agents they never move through us, so per-node normals are safe. They
// rank above agents: when the QP with every constraint hard is infeasible, it is re-solved with
// the static ones hard and the agents soft, and only when that is infeasible too is everything
// soft. A spoofed or misbehaving agent therefore cannot push the vehicle into the ground or a
// mapped obstacle while a feasible way out exists.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "magpie/common/aabb.hpp"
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
  // Static constraints (ground, boxes) kept by more than this at every node of the rollout are
  // left out of the QP, [0, 100] m.
  double static_activation_margin_m = 1.0;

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

// Static constraints of one solve (world frame W, metres).
struct NmpcStaticBox {
  uint32_t id = 0;  // stable per box (the multipliers follow it across ticks)
  common::Aabb box;
};
struct NmpcStatic {
  std::vector<NmpcStaticBox> boxes;  // kept at clearance_m from at every node
  double clearance_m = 1.0;          // centre of the vehicle to the box surface, m
  // p_z >= floor_z_m at every node; -infinity: no floor.
  double floor_z_m = -std::numeric_limits<double>::infinity();
  bool empty() const { return boxes.empty() && !std::isfinite(floor_z_m); }
};

struct NmpcResult {
  bool ok = false;          // finite solution
  InputVector u0 = InputVector::Zero();  // [roll_ref rad, pitch_ref rad, T m/s^2]
  int qp_iterations = 0;
  bool hard_constraints = false;  // agents (and statics) were hard constraints in the last QP
  bool static_hard = false;       // the static constraints were hard in the last QP
  int static_constraints = 0;     // boxes and floor in the last QP (after the activation margin)
  // Predicted, over nodes, boxes and the floor: the smallest distance by which a static
  // constraint is kept (box distance - clearance, z - floor); negative = violated; inf if none.
  double min_static_margin_m = 0.0;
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
  // `statics`: the ground and static obstacles (see above).
  bool Solve(const StateVector& x0, double yaw, const Eigen::Vector3d& f_mps2,
             const Eigen::Matrix3Xd& p_ref, const Eigen::Matrix3Xd& v_ref,
             const std::vector<NmpcObstacle>& obstacles, const NmpcStatic& statics,
             const InputVector& u_prev, double elapsed_s, NmpcResult* result);
  // Without static constraints.
  bool Solve(const StateVector& x0, double yaw, const Eigen::Vector3d& f_mps2,
             const Eigen::Matrix3Xd& p_ref, const Eigen::Matrix3Xd& v_ref,
             const std::vector<NmpcObstacle>& obstacles, const InputVector& u_prev,
             double elapsed_s, NmpcResult* result) {
    return Solve(x0, yaw, f_mps2, p_ref, v_ref, obstacles, NmpcStatic(), u_prev, elapsed_s,
                 result);
  }

  // Predicted states at nodes 0..N and inputs 0..N-1 of the last successful solve.
  const std::vector<StateVector>& predicted_states() const { return x_; }
  const std::vector<InputVector>& predicted_inputs() const { return u_; }

  // Fault injection for tests: the next `ticks` solves report failure.
  void InjectFailures(int ticks) { inject_failures_ = ticks; }

 private:
  struct Multipliers {
    uint64_t key = 0;            // kAgentKey / kBoxKey / kFloorKey | id
    std::vector<double> lambda;  // per node 1..N (index k-1)
    bool seen = false;
  };
  // One constraint source (an agent, a box, the floor), linearised at the current rollout:
  // h_k + grad_k' dp_k <= 0 at nodes k = 1..N (index k).
  struct Constraint {
    uint64_t key = 0;
    bool is_static = false;
    double distance_m = 0.0;  // required distance (agents) or clearance (boxes); 0 for the floor
    std::vector<Eigen::Vector3d> grad;
    std::vector<double> h;
  };
  static constexpr uint64_t kAgentKey = 0;
  static constexpr uint64_t kBoxKey = 1ull << 32;
  static constexpr uint64_t kFloorKey = 2ull << 32;

  void Rollout(const StateVector& x0, double yaw, const Eigen::Vector3d& f, bool jacobians);
  void ClampInputs();
  Multipliers& MultipliersFor(uint64_t key);
  Eigen::Vector3d NormalAt(const NmpcObstacle& ob, int k) const;
  // Linearises every constraint at the current rollout x_ (constraints_).
  void BuildConstraints(const std::vector<NmpcObstacle>& obstacles, const NmpcStatic& statics);
  bool SolveBoxQp(int* iterations);
  // Hard QP with the static constraints and, if with_agents, the agents' constraints.
  bool SolveHardQp(bool with_agents, int* iterations);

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
  std::vector<Constraint> constraints_;  // scratch, rebuilt after every rollout
  size_t num_constraints_ = 0;           // used entries of constraints_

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
