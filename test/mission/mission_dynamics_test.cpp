// The mission logic flying the simulator's hexacopter model (sim::Multicopter: rigid body, FCU
// attitude loop with tau ~ 0.26 s, rotor saturation) in a steady 2 m/s wind, with a PID position
// controller with velocity feed-forward (the simulator's HoverController fed a shifted reference),
// a truth tracker with 3 cm noise that loses the object outside the camera's view or under the
// gripper, and an ideal gripper. Moving objects drive on a 6 m circle. A check that the servoing references
// are trackable with real lag, not the full-stack evaluation (that is magpie_eval_servoing).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>

#include "magpie/mission/mission_logic.hpp"
#include "magpie/sim/hover_controller.hpp"
#include "magpie/sim/multicopter.hpp"

namespace magpie::mission {
namespace {

struct Result {
  bool picked = false;
  bool delivered = false;
  double pick_time_s = 0.0;
  double contact_error_m = 1e9;  // horizontal gripper-object distance at contact
  int failures = 0;
};

Result FlyPickUp(double speed_mps, unsigned seed, double kp_xy, double kd_xy) {
  planning::Region region;
  region.cells.push_back({{0, 0}, {20, 0}, {20, 20}, {0, 20}});
  planning::SweepOptions so;
  so.altitude_m = 8.0;
  MissionOptions o;
  o.takeoff_altitude_m = o.transit_altitude_m = 8.0;
  o.drop_box_W = Eigen::Vector3d(10, -4, 0);
  o.servo.p_BG = Eigen::Vector3d(0, 0, -0.15);
  o.landed_height_m = 0.3;
  o.sweep_passes = 3;  // a moving object can slip past one pass
  std::string error;
  auto logic = MissionLogic::Create(o, planning::PlanSweep(region, {0, 0}, so), nullptr, &error);
  EXPECT_NE(logic, nullptr) << error;
  if (!logic) return {};

  sim::MulticopterState s0;
  s0.p_WB = Eigen::Vector3d(0, 0, 0.2);
  sim::Multicopter mav(sim::MulticopterParams(), s0);
  // a = kp (p_ref - p) + kd (v_ref - v) + ki integral(p_ref - p): the simulator's HoverController
  // (a = kp e - kd v, its own integral off) fed p_ref + (kd/kp) v_ref + (ki/kp) integral.
  sim::HoverControllerOptions hc;
  hc.kp_xy = kp_xy;
  hc.kd_xy = kd_xy;
  const double ki_xy = hc.ki_xy, ki_z = hc.ki_z;
  hc.ki_xy = hc.ki_z = 0.0;
  sim::HoverController controller(hc);
  Eigen::Vector3d integral = Eigen::Vector3d::Zero();
  const Eigen::Vector3d wind(2.0, 0.0, 0.0);

  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.03);
  // Static objects anywhere; moving ones drive on a circle of 6 m radius around the arena centre
  // (turn rate 0.05-0.23 rad/s, like the simulator's smoothly steering discs), in either sense.
  std::uniform_real_distribution<double> place(4.0, 16.0);
  const double phase0 = std::uniform_real_distribution<double>(0, 2 * M_PI)(rng);
  const double sense = rng() % 2 == 0 ? 1.0 : -1.0;
  const Eigen::Vector2d centre(10, 10);
  constexpr double kCircleRadius = 6.0;
  double phase = phase0;
  Eigen::Vector3d object(place(rng), place(rng), 0.05);
  Eigen::Vector3d object_v = Eigen::Vector3d::Zero();
  auto circle = [&](double ph, Eigen::Vector3d* pos, Eigen::Vector3d* vel) {
    pos->head<2>() = centre + kCircleRadius * Eigen::Vector2d(std::cos(ph), std::sin(ph));
    *vel = sense * speed_mps * Eigen::Vector3d(-std::sin(ph), std::cos(ph), 0.0);
  };
  if (speed_mps > 0.0) circle(phase, &object, &object_v);
  bool attached = false;
  const double payload_kg = 0.5;

  Result r;
  MissionInputs in;
  in.has_vehicle = in.has_gripper = in.has_battery = true;
  in.battery.voltage_v = 24.0;
  MissionOutput out;
  const double physics_dt = 1.0 / 400.0;
  int64_t t_ns = 0;
  for (int tick = 0; tick < 20 * 400; ++tick) {  // 400 s at 20 Hz
    // Mission at 20 Hz.
    const Eigen::Vector3d p = mav.state().p_WB;
    const double yaw = sim::RollPitchYawOf(mav.state().q_WB).z();
    const Eigen::Vector3d g = GripperPosition(o.servo, p, yaw);
    in.stamp_ns = t_ns;
    in.vehicle.stamp_ns = t_ns;
    in.vehicle.p_WB = p;
    in.vehicle.v_WB_W = mav.state().v_WB_W;
    in.vehicle.yaw_rad = yaw;
    in.tracks.clear();
    const double view = std::max(0.0, p.z()) * std::tan(0.45);
    if (!attached && (object.head<2>() - p.head<2>()).norm() < view && g.z() - object.z() > 0.4) {
      TrackedObject tr;
      tr.track_id = 1;
      tr.stamp_ns = t_ns;
      tr.color = "red";
      tr.p_WO = object + Eigen::Vector3d(noise(rng), noise(rng), 0);
      tr.v_WO_W = object_v;
      in.tracks.push_back(tr);
    }
    const bool magnet = out.gripper.magnet == MagnetCommand::kOn;
    const bool touching =
        (g.head<2>() - object.head<2>()).norm() < 0.1 && g.z() <= object.z() + 0.03;
    if (!attached && touching && magnet) {
      attached = true;
      r.picked = true;
      r.pick_time_s = 1e-9 * static_cast<double>(t_ns);
      r.contact_error_m = (g.head<2>() - object.head<2>()).norm();
    }
    if (attached && !magnet) {
      attached = false;
      r.delivered = (object.head<2>() - o.drop_box_W.head<2>()).norm() < 1.5;
      object.z() = 0.05;
    }
    in.gripper.hall_contacts = (attached || touching) ? 4 : 0;
    in.command = tick == 0 ? Command::kStart : Command::kNone;
    out = logic->Tick(in);
    if (r.delivered || out.mode == Mode::kLanded) break;

    // Physics at 400 Hz for 50 ms.
    for (int k = 0; k < 20; ++k) {
      Eigen::Vector3d ref = out.reference.p_W;
      if (!out.reference.valid) ref = mav.state().p_WB;
      const Eigen::Vector3d v_ref = out.reference.valid ? out.reference.v_W : Eigen::Vector3d::Zero();
      if (!mav.state().on_ground) {
        integral = (integral + (ref - mav.state().p_WB) * physics_dt).cwiseMax(-5.0).cwiseMin(5.0);
      }
      Eigen::Vector3d shifted = ref;
      shifted.head<2>() += (hc.kd_xy * v_ref.head<2>() + ki_xy * integral.head<2>()) / hc.kp_xy;
      shifted.z() += (hc.kd_z * v_ref.z() + ki_z * integral.z()) / hc.kp_z;
      const sim::AttitudeThrustInput u = controller.Compute(
          mav.state(), 3.6 + (attached ? payload_kg : 0.0), shifted, out.reference.yaw_rad,
          physics_dt);
      mav.Step(physics_dt, u, wind, attached ? payload_kg : 0.0);
      if (attached) {
        object = GripperPosition(o.servo, mav.state().p_WB, 0.0);
      } else {
        if (speed_mps > 0.0 && !r.picked) {
          phase += sense * speed_mps / kCircleRadius * physics_dt;
          circle(phase, &object, &object_v);
        } else {
          object_v.setZero();  // dropped objects lie still
        }
      }
    }
    EXPECT_FALSE(mav.state().crashed) << mav.crash_reason();
    t_ns += 50'000'000;
  }
  r.failures = logic->status().grasp_failures;
  if (!r.delivered && std::getenv("MAGPIE_DEBUG")) {
    for (const auto& tr : logic->status().recent_transitions) {
      std::printf("%7.2f %s -> %s: %s\n", 1e-9 * static_cast<double>(tr.stamp_ns),
                  ModeName(tr.from), ModeName(tr.to), tr.reason.c_str());
    }
  }
  return r;
}

void ExpectPickUps(double speed_mps) {
  int picked = 0, delivered = 0;
  // Position-loop gains (1/s^2, 1/s). The simulator's HoverController default kp = 1.2 is too soft
  // for 5 km/h on a curve: the radial lag v^2 / (R kp) = 0.27 m exceeds the contact funnel (all 5
  // fail), while kp = 4, kd = 3.5 picks 5 of 5. MAGPIE_KP / MAGPIE_KD override them.
  const double kp = std::getenv("MAGPIE_KP") ? std::atof(std::getenv("MAGPIE_KP")) : 4.0;
  const double kd = std::getenv("MAGPIE_KD") ? std::atof(std::getenv("MAGPIE_KD")) : 3.5;
  for (unsigned seed = 1; seed <= 5; ++seed) {
    const Result r = FlyPickUp(speed_mps, seed, kp, kd);
    picked += r.picked;
    delivered += r.delivered;
    if (r.picked) {
      EXPECT_LT(r.contact_error_m, 0.1);
    }
  }
  EXPECT_EQ(picked, 5) << speed_mps << " m/s";
  EXPECT_EQ(delivered, 5) << speed_mps << " m/s";
}

TEST(MissionDynamics, PicksStaticObjectsInWind) { ExpectPickUps(0.0); }
TEST(MissionDynamics, PicksObjectsMovingAt1kmhInWind) { ExpectPickUps(1.0 / 3.6); }
TEST(MissionDynamics, PicksObjectsMovingAt5kmhInWind) { ExpectPickUps(5.0 / 3.6); }

}  // namespace
}  // namespace magpie::mission
