// The FCU's offboard-loss failsafe on the simulator's vehicle: hold, land, disarm; the stack takes
// over again only from a safe state. The negative control is the FCU without it: the last
// command held (what a frozen stack leaves behind) takes the vehicle away.
#include "magpie/sim/fcu_failsafe.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "magpie/sim/hover_controller.hpp"
#include "magpie/sim/multicopter.hpp"

namespace magpie::sim {
namespace {

constexpr double kDt = 0.0025;  // the world's 400 Hz
constexpr int64_t kDtNs = 2'500'000;

struct Flight {
  Multicopter vehicle{MulticopterParams(), [] {
                        MulticopterState s;
                        s.p_WB = Eigen::Vector3d(3, 4, 8);
                        return s;
                      }()};
  HoverController stack;  // stands in for the magpie stack's commands
  FcuFailsafe fcu;
  int64_t now_ns = 0;
  int64_t last_command_ns = -1;
  AttitudeThrustInput applied;
  Eigen::Vector3d wind = Eigen::Vector3d(2.0, 0.0, 0.0);
  double touchdown_speed_mps = 0.0;

  // Steps for `s` seconds; the stack sends a command every 10 ms while `stack_alive`.
  void Run(double s, bool stack_alive, const Eigen::Vector3d& stack_ref = {3, 4, 8}) {
    for (int i = 0; i < static_cast<int>(std::lround(s / kDt)); ++i) {
      now_ns += kDtNs;
      if (stack_alive && now_ns % 10'000'000 == 0) {
        applied = stack.Compute(vehicle.state(), vehicle.params().mass_kg, stack_ref, 0.0, 0.01);
        last_command_ns = now_ns;
      }
      AttitudeThrustInput u = applied;
      fcu.Step(now_ns, last_command_ns, vehicle.state(), vehicle.params().mass_kg, 0.0, &u);
      const bool was_airborne = !vehicle.state().on_ground;
      const double vz = vehicle.state().v_WB_W.z();
      vehicle.Step(kDt, u, wind, 0.0);
      if (was_airborne && vehicle.state().on_ground) touchdown_speed_mps = -vz;
    }
  }
};

TEST(FcuFailsafe, AStackThatStopsIsHeldThenLandedGentlyAndDisarmed) {
  Flight f;
  f.Run(5.0, true);
  ASSERT_EQ(f.fcu.mode(), FcuMode::kOffboard);
  const Eigen::Vector3d stopped_at = f.vehicle.state().p_WB;
  f.Run(0.4, false);
  EXPECT_EQ(f.fcu.mode(), FcuMode::kOffboard);  // within the command timeout
  f.Run(0.2, false);
  EXPECT_EQ(f.fcu.mode(), FcuMode::kHold);
  f.Run(2.0, false);
  EXPECT_EQ(f.fcu.mode(), FcuMode::kLand);
  EXPECT_LT((f.vehicle.state().p_WB - stopped_at).norm(), 0.5);  // held in 2 m/s wind
  f.Run(25.0, false);
  EXPECT_EQ(f.fcu.mode(), FcuMode::kDisarmed);
  EXPECT_TRUE(f.vehicle.state().on_ground);
  EXPECT_FALSE(f.vehicle.state().crashed) << f.vehicle.crash_reason();
  EXPECT_LT(f.touchdown_speed_mps, 1.2);
  EXPECT_GT(f.touchdown_speed_mps, 0.2);
  EXPECT_LT((f.vehicle.state().p_WB.head<2>() - stopped_at.head<2>()).norm(), 1.0);
  EXPECT_EQ(f.fcu.activations(), 1);
}

TEST(FcuFailsafe, NegativeControlTheHeldLastCommandDoesNotLand) {
  // The FCU without a failsafe keeps the frozen stack's last command: in 2 m/s wind the vehicle
  // drifts off (the stack's last tilt compensated the wind at one instant, nothing corrects).
  Flight f;
  f.Run(5.0, true);
  const Eigen::Vector3d stopped_at = f.vehicle.state().p_WB;
  for (int i = 0; i < static_cast<int>(20.0 / kDt); ++i) {
    f.vehicle.Step(kDt, f.applied, f.wind + Eigen::Vector3d(0, 1.0, 0), 0.0);
  }
  EXPECT_FALSE(f.vehicle.state().on_ground);
  EXPECT_GT((f.vehicle.state().p_WB - stopped_at).norm(), 5.0);
}

TEST(FcuFailsafe, TheStackTakesOverAgainOnlyWhenSteadyAndNotInTheLastMetres) {
  Flight f;
  FcuFailsafeOptions o;
  o.min_resume_height_m = 3.0;
  f.fcu = FcuFailsafe(o);
  f.Run(5.0, true);
  f.Run(1.0, false);
  ASSERT_EQ(f.fcu.mode(), FcuMode::kHold);
  // A stuttering stack (commands for 0.5 s, then a 0.6 s gap) never gets control back.
  for (int k = 0; k < 3; ++k) {
    f.Run(0.5, true);
    f.Run(0.6, false);
    EXPECT_NE(f.fcu.mode(), FcuMode::kOffboard);
  }
  // A steady stack does, after resume_s, at a safe height.
  f.Run(1.2, true);
  EXPECT_EQ(f.fcu.mode(), FcuMode::kOffboard);
  EXPECT_EQ(f.fcu.resumptions(), 1);
  // Below min_resume_height_m the failsafe landing finishes first; then the stack may take
  // off again from the ground.
  f.Run(1.0, false);
  while (f.vehicle.state().p_WB.z() > 2.9 && f.now_ns < 200'000'000'000) f.Run(0.1, false);
  ASSERT_EQ(f.fcu.mode(), FcuMode::kLand);
  f.Run(1.5, true);
  EXPECT_EQ(f.fcu.mode(), FcuMode::kLand);
  EXPECT_GT(f.vehicle.state().p_WB.z(), 1.0);
  f.Run(8.0, true);
  EXPECT_EQ(f.fcu.resumptions(), 2);  // disarmed on the ground, then resumed
  EXPECT_FALSE(f.vehicle.state().crashed);
}

TEST(FcuFailsafe, ALandedVehicleWhoseStackStopsIsDisarmedNotLifted) {
  Flight f;
  f.vehicle.Reset(MulticopterState{});  // resting on the ground
  f.applied = AttitudeThrustInput{};     // the stack's motors-off command
  f.last_command_ns = 0;
  f.Run(3.0, false);
  EXPECT_EQ(f.fcu.mode(), FcuMode::kDisarmed);
  EXPECT_TRUE(f.vehicle.state().on_ground);
}

TEST(FcuFailsafe, NeverCommandedMeansNeverArmed) {
  FcuFailsafe fcu;
  MulticopterState s;
  AttitudeThrustInput u;
  EXPECT_FALSE(fcu.Step(1'000'000'000, -1, s, 3.6, 0.0, &u));
  EXPECT_EQ(fcu.mode(), FcuMode::kOffboard);
  FcuFailsafeOptions bad;
  bad.land_speed_mps = 0.0;
  EXPECT_NE(bad.Validate().find("land_speed_mps"), std::string::npos);
}

}  // namespace
}  // namespace magpie::sim
