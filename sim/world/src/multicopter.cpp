#include "magpie/sim/multicopter.hpp"

#include "magpie/common/rotation.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace magpie::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Matrix3d Hat(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(),  //
      v.z(), 0.0, -v.x(),   //
      -v.y(), v.x(), 0.0;
  return m;
}

Eigen::Vector3d Vee(const Eigen::Matrix3d& m) { return {m(2, 1), m(0, 2), m(1, 0)}; }

bool AllFinite(const AttitudeThrustInput& u) {
  return std::isfinite(u.roll_rad) && std::isfinite(u.pitch_rad) &&
         std::isfinite(u.yaw_rate_radps) && std::isfinite(u.thrust_n);
}

// Appends "name = value, expected <what>" if !ok and nothing was reported yet.
void Check(std::ostringstream& out, bool ok, const char* name, double value, const char* what) {
  if (!ok && out.tellp() == 0) out << name << " = " << value << ", expected " << what;
}

}  // namespace

std::string MulticopterParams::Validate() const {
  std::ostringstream o;
  auto in = [](double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; };
  auto pos = [](double v) { return std::isfinite(v) && v > 0.0; };
  Check(o, in(mass_kg, 1e-3, 50.0), "mass_kg", mass_kg, "a number in (0, 50]");
  for (int i = 0; i < 3; ++i) {
    Check(o, pos(inertia_kgm2[i]), "inertia_kgm2", inertia_kgm2[i], "three numbers > 0");
  }
  Check(o, in(drag_coeff_x, 0, 100), "drag_coeff_x", drag_coeff_x, "a number in [0, 100]");
  Check(o, in(drag_coeff_y, 0, 100), "drag_coeff_y", drag_coeff_y, "a number in [0, 100]");
  Check(o, in(drag_coeff_z, 0, 100), "drag_coeff_z", drag_coeff_z, "a number in [0, 100]");
  Check(o, in(roll_pitch_tau_s, 0.02, 2.0), "roll_pitch_tau_s", roll_pitch_tau_s,
        "a number in [0.02, 2]");
  Check(o, in(roll_pitch_gain, 0.5, 1.5), "roll_pitch_gain", roll_pitch_gain,
        "a number in [0.5, 1.5]");
  Check(o, in(yaw_rate_tau_s, 0.01, 2.0), "yaw_rate_tau_s", yaw_rate_tau_s,
        "a number in [0.01, 2]");
  Check(o, in(max_tilt_cmd_rad, 1e-3, 1.2), "max_tilt_cmd_rad", max_tilt_cmd_rad,
        "a number in (0, 1.2]");
  Check(o, pos(max_yaw_rate_radps), "max_yaw_rate_radps", max_yaw_rate_radps, "a number > 0");
  Check(o, in(yaw_reference_limit_rad, 1e-6, kPi), "yaw_reference_limit_rad", yaw_reference_limit_rad,
        "a number in (0, pi]");
  Check(o, in(attitude_natural_freq_radps, 5, 100), "attitude_natural_freq_radps",
        attitude_natural_freq_radps, "a number in [5, 100]");
  Check(o, in(attitude_damping, 0.3, 2.0), "attitude_damping", attitude_damping,
        "a number in [0.3, 2]");
  Check(o, pos(arm_length_m), "arm_length_m", arm_length_m, "a number > 0");
  Check(o, pos(rotor_max_thrust_n), "rotor_max_thrust_n", rotor_max_thrust_n, "a number > 0");
  Check(o,
        std::isfinite(rotor_min_thrust_n) && rotor_min_thrust_n >= 0.0 &&
            rotor_min_thrust_n < rotor_max_thrust_n,
        "rotor_min_thrust_n", rotor_min_thrust_n, "a number in [0, rotor_max_thrust_n)");
  Check(o, in(min_thrust_n, 0.0, kNumRotors * rotor_max_thrust_n), "min_thrust_n", min_thrust_n,
        "a number in [0, 6 * rotor_max_thrust_n]");
  Check(o, in(max_thrust_n, min_thrust_n, kNumRotors * rotor_max_thrust_n) && max_thrust_n > 0,
        "max_thrust_n", max_thrust_n, "a number in (min_thrust_n, 6 * rotor_max_thrust_n]");
  Check(o, pos(rotor_moment_coeff_m), "rotor_moment_coeff_m", rotor_moment_coeff_m, "a number > 0");
  Check(o, pos(rotor_diameter_m), "rotor_diameter_m", rotor_diameter_m, "a number > 0");
  Check(o, in(figure_of_merit, 1e-3, 1.0), "figure_of_merit", figure_of_merit,
        "a number in (0, 1]");
  Check(o, in(motor_efficiency, 1e-3, 1.0), "motor_efficiency", motor_efficiency,
        "a number in (0, 1]");
  Check(o, pos(air_density_kgpm3), "air_density_kgpm3", air_density_kgpm3, "a number > 0");
  Check(o, in(contact_height_m, 0.0, 5.0), "contact_height_m", contact_height_m,
        "a number in [0, 5]");
  Check(o, in(collision_radius_m, 1e-3, 10.0), "collision_radius_m", collision_radius_m,
        "a number in (0, 10]");
  Check(o, in(yaw_thrust_share, 0.0, 1.0), "yaw_thrust_share", yaw_thrust_share,
        "a number in [0, 1]");
  Check(o, in(ground_friction_coeff, 0.0, 2.0), "ground_friction_coeff", ground_friction_coeff,
        "a number in [0, 2]");
  Check(o, in(ground_settle_rate_radps, 1e-3, 100.0), "ground_settle_rate_radps",
        ground_settle_rate_radps, "a number in (0, 100]");
  Check(o, in(crash_tilt_rad, 1e-3, kPi), "crash_tilt_rad", crash_tilt_rad, "a number in (0, pi]");
  Check(o, pos(crash_impact_speed_mps), "crash_impact_speed_mps", crash_impact_speed_mps,
        "a number > 0");
  Check(o, pos(crash_landing_tilt_rad), "crash_landing_tilt_rad", crash_landing_tilt_rad,
        "a number > 0");
  Check(o, pos(crash_landing_horizontal_speed_mps), "crash_landing_horizontal_speed_mps",
        crash_landing_horizontal_speed_mps, "a number > 0");
  return o.str();
}

Eigen::Vector3d RollPitchYawOf(const Eigen::Quaterniond& q_WB) { return common::EulerZyxOf(q_WB); }

Eigen::Quaterniond QuaternionFromRollPitchYaw(double roll_rad, double pitch_rad, double yaw_rad) {
  return common::QuaternionFromEulerZyx(roll_rad, pitch_rad, yaw_rad);
}

double TiltOf(const Eigen::Quaterniond& q_WB) {
  const double c = (q_WB.normalized() * Eigen::Vector3d::UnitZ()).z();
  return std::acos(std::clamp(c, -1.0, 1.0));
}

struct Multicopter::X {
  Eigen::Vector3d p, v;
  Eigen::Vector4d q;  // (x, y, z, w) coefficients, as Eigen stores them
  Eigen::Vector3d w;
  Eigen::Vector4d ref;  // roll, pitch, yaw rate, yaw

  X Plus(const X& d, double h) const {
    return X{p + h * d.p, v + h * d.v, q + h * d.q, w + h * d.w, ref + h * d.ref};
  }
};

Multicopter::Multicopter(const MulticopterParams& params, const MulticopterState& initial)
    : params_(params) {
  if (!params_.Validate().empty()) {
    params_ = MulticopterParams();
    params_valid_ = false;
  }
  for (int k = 0; k < kNumRotors; ++k) {
    const double azimuth = (30.0 + 60.0 * k) * kPi / 180.0;
    const double x = params_.arm_length_m * std::cos(azimuth);
    const double y = params_.arm_length_m * std::sin(azimuth);
    const double spin = (k % 2 == 0) ? 1.0 : -1.0;
    allocation_(0, k) = 1.0;
    allocation_(1, k) = y;   // roll torque: thrust at +y rolls about +x
    allocation_(2, k) = -x;  // pitch torque: thrust at +x pitches about -y
    allocation_(3, k) = spin * params_.rotor_moment_coeff_m;
  }
  allocation_pinv_ = allocation_.transpose() * (allocation_ * allocation_.transpose()).inverse();
  Reset(initial);
}

void Multicopter::Reset(const MulticopterState& state) {
  state_ = state;
  if (!state_.p_WB.allFinite() || !state_.v_WB_W.allFinite() || !state_.q_WB.coeffs().allFinite() ||
      state_.q_WB.norm() < 1e-9 || !state_.w_B.allFinite()) {
    ++rejected_inputs_;  // a non-finite state is replaced by resting at the origin
    state_ = MulticopterState();
  }
  state_.q_WB.normalize();
  const Eigen::Vector3d rpy = RollPitchYawOf(state_.q_WB);
  ref_roll_ = rpy.x();
  ref_pitch_ = rpy.y();
  ref_yaw_ = rpy.z();
  ref_yaw_rate_ = 0.0;
  crash_reason_.clear();
  if (state_.crashed) crash_reason_ = "reset crashed";
  if (state_.p_WB.z() <= params_.contact_height_m) SettleOnGround();
  rotor_thrusts_n_.fill(0.0);
  acceleration_W_.setZero();
  specific_force_B_ = state_.q_WB.conjugate() * Eigen::Vector3d(0.0, 0.0, kGravity);
}

void Multicopter::SettleOnGround() {
  state_.p_WB.z() = params_.contact_height_m;
  // The gear stops the vertical motion; horizontal motion slides out under friction (Slide).
  state_.v_WB_W.z() = 0.0;
  if (state_.crashed) state_.v_WB_W.setZero();
  state_.w_B.setZero();
  state_.on_ground = true;
  if (!state_.crashed) ref_yaw_ = RollPitchYawOf(state_.q_WB).z();
}

void Multicopter::Slide(double dt_s) {
  Eigen::Vector2d v = state_.v_WB_W.head<2>();
  const double speed = v.norm();
  if (speed <= 0.0) return;
  const double dv = std::min(speed, params_.ground_friction_coeff * kGravity * dt_s);
  v *= (speed - dv) / speed;
  state_.p_WB.head<2>() += 0.5 * (state_.v_WB_W.head<2>() + v) * dt_s;
  state_.v_WB_W.head<2>() = v;
}

void Multicopter::TipLevel(double dt_s) {
  state_.w_B.setZero();
  if (state_.crashed) return;
  const double yaw = RollPitchYawOf(state_.q_WB).z();
  const Eigen::Quaterniond level = QuaternionFromRollPitchYaw(0.0, 0.0, yaw);
  const Eigen::AngleAxisd to_level(state_.q_WB.conjugate() * level);  // in B
  const double step = std::min(to_level.angle(), params_.ground_settle_rate_radps * dt_s);
  if (step <= 0.0) return;
  state_.q_WB = (state_.q_WB * Eigen::Quaterniond(Eigen::AngleAxisd(step, to_level.axis())))
                    .normalized();
  state_.w_B = to_level.axis() * (step / dt_s);
}

void Multicopter::Crash(const std::string& reason) {
  if (state_.crashed) return;
  state_.crashed = true;
  crash_reason_ = reason;
}

double Multicopter::total_thrust_n() const {
  double sum = 0.0;
  for (const double f : rotor_thrusts_n_) sum += f;
  return sum;
}

double Multicopter::electrical_power_w() const {
  const double area = kPi * 0.25 * params_.rotor_diameter_m * params_.rotor_diameter_m;
  const double k =
      1.0 / (params_.figure_of_merit * std::sqrt(2.0 * params_.air_density_kgpm3 * area) *
             params_.motor_efficiency);
  double power = 0.0;
  for (const double f : rotor_thrusts_n_) power += k * std::pow(std::max(0.0, f), 1.5);
  return power;
}

Multicopter::X Multicopter::Derivative(const X& x, const AttitudeThrustInput& u,
                                       const Eigen::Vector3d& wind, double mass,
                                       std::array<double, kNumRotors>* rotors,
                                       Eigen::Vector3d* f_B) const {
  const MulticopterParams& pr = params_;
  X d;
  // FCU reference model: first order towards the clamped command.
  const double tau = pr.roll_pitch_tau_s;
  const double roll_c =
      std::clamp(u.roll_rad, -pr.max_tilt_cmd_rad, pr.max_tilt_cmd_rad) * pr.roll_pitch_gain;
  const double pitch_c =
      std::clamp(u.pitch_rad, -pr.max_tilt_cmd_rad, pr.max_tilt_cmd_rad) * pr.roll_pitch_gain;
  const double yaw_rate_c =
      std::clamp(u.yaw_rate_radps, -pr.max_yaw_rate_radps, pr.max_yaw_rate_radps);
  d.ref(0) = (roll_c - x.ref(0)) / tau;
  d.ref(1) = (pitch_c - x.ref(1)) / tau;
  d.ref(2) = (yaw_rate_c - x.ref(2)) / pr.yaw_rate_tau_s;
  d.ref(3) = x.ref(2);
  const Eigen::Vector3d eul_dot(d.ref(0), d.ref(1), d.ref(3));
  const Eigen::Vector3d eul_ddot(-d.ref(0) / tau, -d.ref(1) / tau, d.ref(2));

  // Desired body rate and acceleration from the ZYX Euler kinematics w = W(phi, theta) eul_dot.
  const double sp = std::sin(x.ref(0)), cp = std::cos(x.ref(0));
  const double st = std::sin(x.ref(1)), ct = std::cos(x.ref(1));
  Eigen::Matrix3d w_mat;
  w_mat << 1.0, 0.0, -st,  //
      0.0, cp, sp * ct,    //
      0.0, -sp, cp * ct;
  const double pd = eul_dot.x(), td = eul_dot.y();
  Eigen::Matrix3d w_mat_dot;
  w_mat_dot << 0.0, 0.0, -ct * td,                 //
      0.0, -sp * pd, cp * ct * pd - sp * st * td,  //
      0.0, -cp * pd, -sp * ct * pd - cp * st * td;
  const Eigen::Vector3d w_d = w_mat * eul_dot;
  const Eigen::Vector3d w_d_dot = w_mat * eul_ddot + w_mat_dot * eul_dot;

  // Geometric attitude control on SO(3) (Lee, Leok, McClamroch 2010).
  const Eigen::Quaterniond q(x.q(3), x.q(0), x.q(1), x.q(2));
  const Eigen::Matrix3d r = q.normalized().toRotationMatrix();
  const Eigen::Matrix3d r_d =
      QuaternionFromRollPitchYaw(x.ref(0), x.ref(1), x.ref(3)).toRotationMatrix();
  const Eigen::Matrix3d rt_rd = r.transpose() * r_d;
  const Eigen::Vector3d e_r = 0.5 * Vee(r_d.transpose() * r - rt_rd);
  const Eigen::Vector3d e_w = x.w - rt_rd * w_d;
  const Eigen::Vector3d inertia = pr.inertia_kgm2;
  const double kp = pr.attitude_natural_freq_radps * pr.attitude_natural_freq_radps;
  const double kd = 2.0 * pr.attitude_damping * pr.attitude_natural_freq_radps;
  const Eigen::Vector3d jw = inertia.cwiseProduct(x.w);
  const Eigen::Vector3d moment_cmd = inertia.cwiseProduct(-kp * e_r - kd * e_w) + x.w.cross(jw) -
                                     inertia.cwiseProduct(Hat(x.w) * rt_rd * w_d - rt_rd * w_d_dot);

  // Mixer with the priorities of a real flight controller (PX4's multirotor mixer): roll and
  // pitch torque first (scaled down only if the full rotor range cannot produce them), then
  // collective thrust, and yaw torque last, with whatever rotor range is left. Yaw is the weak
  // axis of a multicopter (reaction torque only): letting it take thrust makes a yaw transient
  // cost lift, and a vehicle descending fast cannot stop.
  Eigen::Matrix<double, kNumRotors, 1> f;
  if (state_.crashed) {
    f.setZero();
  } else {
    const double fmin = pr.rotor_min_thrust_n, fmax = pr.rotor_max_thrust_n;
    const double thrust_c = std::clamp(u.thrust_n, pr.min_thrust_n, pr.max_thrust_n);
    Eigen::Matrix<double, kNumRotors, 1> f_rp =
        allocation_pinv_ * Eigen::Vector4d(0.0, moment_cmd.x(), moment_cmd.y(), 0.0);
    const Eigen::Matrix<double, kNumRotors, 1> f_y =
        allocation_pinv_ * Eigen::Vector4d(0.0, 0.0, 0.0, moment_cmd.z());
    const double spread = f_rp.maxCoeff() - f_rp.minCoeff();
    if (spread > fmax - fmin) f_rp *= (fmax - fmin) / spread;
    const double lo = fmin - f_rp.minCoeff(), hi = fmax - f_rp.maxCoeff();
    const double nominal = std::clamp(thrust_c / kNumRotors, lo, hi);
    // Largest yaw share k in [0, 1] keeping every rotor inside [fmin, fmax] for a collective.
    const auto yaw_share = [&](double base) {
      double k = 1.0;
      for (int i = 0; i < kNumRotors; ++i) {
        const double at = f_rp(i) + base;
        if (f_y(i) > 1e-12) k = std::min(k, std::max(0.0, (fmax - at) / f_y(i)));
        if (f_y(i) < -1e-12) k = std::min(k, std::max(0.0, (fmin - at) / f_y(i)));
      }
      return k;
    };
    // Yaw may move the collective by up to yaw_thrust_share of the command (PX4 lets yaw raise
    // the thrust by 15 % near saturation), never further.
    double base = nominal, k = yaw_share(nominal);
    if (k < 1.0) {
      const double span = pr.yaw_thrust_share * nominal;
      for (int j = -8; j <= 8; ++j) {
        const double b = std::clamp(nominal + span * j / 8.0, lo, hi);
        const double kb = yaw_share(b);
        if (kb > k + 1e-9 || (kb > k - 1e-9 && std::abs(b - nominal) < std::abs(base - nominal))) {
          k = kb;
          base = b;
        }
      }
    }
    f = (f_rp.array() + base + k * f_y.array()).cwiseMax(fmin).cwiseMin(fmax).matrix();
  }
  const Eigen::Vector4d wrench = allocation_ * f;
  if (rotors != nullptr) {
    for (int k = 0; k < kNumRotors; ++k) (*rotors)[k] = f(k);
  }
  const Eigen::Vector3d moment(wrench(1), wrench(2), wrench(3));

  // Translational dynamics: thrust and linear drag on the air-relative velocity in B.
  const Eigen::Vector3d v_rel_b = r.transpose() * (x.v - wind);
  const Eigen::Vector3d drag_b(-pr.drag_coeff_x * v_rel_b.x(), -pr.drag_coeff_y * v_rel_b.y(),
                               -pr.drag_coeff_z * v_rel_b.z());
  const Eigen::Vector3d specific_force_b = (Eigen::Vector3d(0.0, 0.0, wrench(0)) + drag_b) / mass;
  if (f_B != nullptr) *f_B = specific_force_b;
  d.p = x.v;
  d.v = r * specific_force_b - Eigen::Vector3d(0.0, 0.0, kGravity);
  const Eigen::Quaterniond q_dot(q * Eigen::Quaterniond(0.0, x.w.x(), x.w.y(), x.w.z()));
  d.q = 0.5 * q_dot.coeffs();
  d.w = (moment - x.w.cross(jw)).cwiseQuotient(inertia);
  return d;
}

void Multicopter::Step(double dt_s, const AttitudeThrustInput& input,
                       const Eigen::Vector3d& wind_W_mps, double payload_mass_kg) {
  if (!std::isfinite(dt_s) || dt_s <= 0.0 || dt_s > 0.02) {
    ++rejected_inputs_;
    return;
  }
  AttitudeThrustInput u = input;
  if (!AllFinite(u)) {
    ++rejected_inputs_;
    u = last_input_;
  }
  last_input_ = u;
  Eigen::Vector3d wind = wind_W_mps;
  if (!wind.allFinite()) wind.setZero();
  const double mass =
      params_.mass_kg + (std::isfinite(payload_mass_kg) ? std::max(0.0, payload_mass_kg) : 0.0);

  X x{state_.p_WB, state_.v_WB_W, state_.q_WB.coeffs(), state_.w_B,
      Eigen::Vector4d(ref_roll_, ref_pitch_, ref_yaw_rate_, ref_yaw_)};

  if (state_.on_ground) {
    const double thrust_c =
        state_.crashed
            ? 0.0
            : std::min(std::clamp(u.thrust_n, params_.min_thrust_n, params_.max_thrust_n),
                       kNumRotors * params_.rotor_max_thrust_n);
    if (state_.crashed || thrust_c <= mass * kGravity) {
      // Resting: the gear carries the weight. Only the FCU reference evolves; its yaw follows
      // the vehicle so nothing winds up while the vehicle cannot turn.
      // The reference model is linear with a constant target c = ref + tau * ref_dot: update it
      // exactly.
      const X d = Derivative(x, u, wind, mass, nullptr, nullptr);
      const double tau = params_.roll_pitch_tau_s;
      const double a_rp = std::exp(-dt_s / tau);
      const double roll_target = ref_roll_ + d.ref(0) * tau;
      const double pitch_target = ref_pitch_ + d.ref(1) * tau;
      ref_roll_ = roll_target + (ref_roll_ - roll_target) * a_rp;
      ref_pitch_ = pitch_target + (ref_pitch_ - pitch_target) * a_rp;
      ref_yaw_rate_ = 0.0;
      TipLevel(dt_s);
      const Eigen::Vector3d v_before = state_.v_WB_W;
      Slide(dt_s);
      ref_yaw_ = RollPitchYawOf(state_.q_WB).z();
      for (double& f : rotor_thrusts_n_) f = state_.crashed ? 0.0 : thrust_c / kNumRotors;
      saturated_ = false;
      acceleration_W_ = (state_.v_WB_W - v_before) / dt_s;
      specific_force_B_ =
          state_.q_WB.conjugate() * (acceleration_W_ + Eigen::Vector3d(0.0, 0.0, kGravity));
      return;
    }
    state_.on_ground = false;  // Lift-off.
  }

  const X k1 = Derivative(x, u, wind, mass, nullptr, nullptr);
  const X k2 = Derivative(x.Plus(k1, 0.5 * dt_s), u, wind, mass, nullptr, nullptr);
  const X k3 = Derivative(x.Plus(k2, 0.5 * dt_s), u, wind, mass, nullptr, nullptr);
  const X k4 = Derivative(x.Plus(k3, dt_s), u, wind, mass, nullptr, nullptr);
  X x1 = x;
  x1.p += dt_s / 6.0 * (k1.p + 2.0 * k2.p + 2.0 * k3.p + k4.p);
  x1.v += dt_s / 6.0 * (k1.v + 2.0 * k2.v + 2.0 * k3.v + k4.v);
  x1.q += dt_s / 6.0 * (k1.q + 2.0 * k2.q + 2.0 * k3.q + k4.q);
  x1.w += dt_s / 6.0 * (k1.w + 2.0 * k2.w + 2.0 * k3.w + k4.w);
  x1.ref += dt_s / 6.0 * (k1.ref + 2.0 * k2.ref + 2.0 * k3.ref + k4.ref);
  x1.q.normalize();

  state_.p_WB = x1.p;
  state_.v_WB_W = x1.v;
  state_.q_WB = Eigen::Quaterniond(x1.q(3), x1.q(0), x1.q(1), x1.q(2));
  state_.w_B = x1.w;
  ref_roll_ = x1.ref(0);
  ref_pitch_ = x1.ref(1);
  ref_yaw_rate_ = x1.ref(2);
  ref_yaw_ = std::remainder(x1.ref(3), 2.0 * kPi);
  // Keep the yaw reference on the same branch as the vehicle's yaw.
  const double yaw = RollPitchYawOf(state_.q_WB).z();
  ref_yaw_ = yaw + std::clamp(std::remainder(ref_yaw_ - yaw, 2.0 * kPi), -params_.yaw_reference_limit_rad,
                              params_.yaw_reference_limit_rad);

  Eigen::Vector3d f_b;
  x1.ref(3) = ref_yaw_;
  const X d1 = Derivative(x1, u, wind, mass, &rotor_thrusts_n_, &f_b);
  specific_force_B_ = f_b;
  acceleration_W_ = d1.v;
  saturated_ = false;
  for (const double f : rotor_thrusts_n_) {
    if (f <= params_.rotor_min_thrust_n + 1e-9 || f >= params_.rotor_max_thrust_n - 1e-9) {
      saturated_ = true;
    }
  }

  const double tilt = TiltOf(state_.q_WB);
  if (!state_.crashed && tilt > params_.crash_tilt_rad) Crash("tilt beyond crash_tilt_rad");

  if (state_.p_WB.z() < params_.contact_height_m) {
    const double down_speed = -state_.v_WB_W.z();
    const double horizontal_speed = state_.v_WB_W.head<2>().norm();
    if (!state_.crashed) {
      if (down_speed > params_.crash_impact_speed_mps) {
        Crash("ground impact faster than crash_impact_speed_mps");
      } else if (tilt > params_.crash_landing_tilt_rad) {
        Crash("touchdown tilted beyond crash_landing_tilt_rad");
      } else if (horizontal_speed > params_.crash_landing_horizontal_speed_mps) {
        Crash("touchdown faster than crash_landing_horizontal_speed_mps");
      }
    }
    SettleOnGround();
    acceleration_W_.setZero();
    specific_force_B_ = state_.q_WB.conjugate() * Eigen::Vector3d(0.0, 0.0, kGravity);
  }
}

}  // namespace magpie::sim
