// Mission FSM tests with a fake, deterministic world: the vehicle follows the position reference
// kinematically (v = 2 (p_ref - p) + v_ref, |v| <= 5 m/s), objects move at constant velocity, the
// "tracker" reports every object within the camera's view, and the Hall sensors report contact
// when the gripper presses on an object.
#include "magpie/mission/mission_logic.hpp"
#include "magpie/mission/command_filter.hpp"

#include <algorithm>
#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include <cmath>
#include <iterator>

namespace magpie::mission {
namespace {

constexpr int64_t kTickNs = 50'000'000;  // 20 Hz
constexpr double kTickS = 0.05;

planning::SweepPlan SmallPlan() {
  planning::Region region;
  region.cells.push_back({{0, 0}, {20, 0}, {20, 20}, {0, 20}});
  region.area_m2 = 400;
  planning::SweepOptions so;
  so.altitude_m = 10.0;
  return planning::PlanSweep(region, {0, 0}, so);
}

MissionOptions Defaults() {
  MissionOptions o;
  o.agent_id = "mav1";
  o.takeoff_altitude_m = 10.0;
  o.transit_altitude_m = 10.0;
  o.drop_box_W = Eigen::Vector3d(10, -5, 0);
  o.servo.p_BG = Eigen::Vector3d(0, 0, -0.3);
  return o;
}

struct FakeObject {
  Eigen::Vector3d p;
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  std::string color = "red";
  bool attached = false;
  bool delivered = false;
};

class Sim {
 public:
  explicit Sim(const MissionOptions& o = Defaults(), planning::SweepPlan plan = SmallPlan(),
               const planning::ObstacleMap* map = nullptr)
      : options(o) {
    std::string error;
    logic = MissionLogic::Create(o, std::move(plan), map, &error);
    EXPECT_NE(logic, nullptr) << error;
    in.has_vehicle = in.has_gripper = in.has_battery = true;
  }

  // One 50 ms tick of the fake world, then the logic.
  const MissionOutput& Step(Command cmd = Command::kNone) {
    t += kTickNs;
    if (follow && out.reference.valid) {
      Eigen::Vector3d vel = 2.0 * (out.reference.p_W - p) + out.reference.v_W;
      if (vel.norm() > 5.0) vel *= 5.0 / vel.norm();
      p += vel * kTickS;
      v = vel;
    } else {
      v.setZero();
    }
    p.z() = std::max(p.z(), 0.0);
    const bool magnet = out.gripper.magnet == MagnetCommand::kOn;
    const Eigen::Vector3d g = p + options.servo.p_BG;
    contacts = 0;
    for (auto& o : objects) {
      if (o.delivered) continue;
      if (o.attached) {
        if (!magnet) {
          o.attached = false;
          o.delivered = (o.p.head<2>() - options.drop_box_W.head<2>()).norm() < 1.5;
          o.p.z() = 0.1;
        } else {
          o.p = g;
          contacts = 4;
        }
        continue;
      }
      o.p.head<2>() += o.v.head<2>() * kTickS;
      for (int k = 0; k < 2; ++k) {  // moving objects bounce off the arena's walls
        if ((o.p[k] < arena_min && o.v[k] < 0) || (o.p[k] > arena_max && o.v[k] > 0)) {
          o.v[k] = -o.v[k];
        }
      }
      const bool touching =
          (g.head<2>() - o.p.head<2>()).norm() < 0.15 && g.z() <= o.p.z() + 0.05;
      if (touching) {
        contacts = 4;
        if (magnet && !paint_blocks_grip) o.attached = true;
      }
    }
    if (forced_contacts >= 0) contacts = forced_contacts;
    in.tracks.clear();
    for (size_t i = 0; i < objects.size(); ++i) {
      const auto& o = objects[i];
      if (!visible || o.delivered || o.attached) continue;
      if (p.z() + options.servo.p_BG.z() - o.p.z() < hidden_below_m) continue;  // gripper hides it
      if ((o.p.head<2>() - p.head<2>()).norm() > std::max(1.0, p.z() * std::tan(0.45))) continue;
      TrackedObject tr;
      tr.track_id = static_cast<uint32_t>(i + 1);
      tr.stamp_ns = t;
      tr.p_WO = o.p;
      tr.v_WO_W = o.v;
      tr.color = o.color;
      in.tracks.push_back(tr);
    }
    in.stamp_ns = t;
    if (odometry) {
      in.vehicle.stamp_ns = t;
      in.vehicle.p_WB = p + Eigen::Vector3d(0, 0, z_bias);
      in.vehicle.v_WB_W = v + v_bias;
    }
    in.gripper.stamp_ns = t;
    in.gripper.hall_contacts = contacts;
    in.gripper.magnet_on = magnet;
    in.battery.stamp_ns = t;
    in.battery.voltage_v = battery_v;
    in.peers = peers;
    in.command = cmd;
    out = logic->Tick(in);
    return out;
  }

  bool RunUntil(Mode m, double max_s) {
    for (int i = 0; i < static_cast<int>(max_s / kTickS); ++i) {
      if (Step().mode == m) return true;
    }
    return false;
  }
  void Run(double s) {
    for (int i = 0; i < static_cast<int>(s / kTickS); ++i) Step();
  }
  Mode mode() const { return logic->mode(); }
  const Transition& Last() const { return logic->status().recent_transitions.back(); }

  // Drives the mission into `m` along the nominal path (object at (4, 8)).
  void Reach(Mode m) {
    if (objects.empty()) objects.push_back(FakeObject{Eigen::Vector3d(4, 8, 0.1)});
    if (mode() == Mode::kIdle) Step(Command::kStart);
    const Mode path[] = {Mode::kTakeOff, Mode::kExplore, Mode::kServo, Mode::kGrasp,
                         Mode::kVerifyGrasp, Mode::kDeliver, Mode::kRelease};
    size_t next = 0;  // the states up to the current one are done
    for (size_t i = 0; i < std::size(path); ++i) {
      if (path[i] == mode()) next = i + 1;
    }
    for (size_t i = next; i < std::size(path); ++i) {
      const Mode s = path[i];
      if (mode() == m) return;
      ASSERT_TRUE(RunUntil(s, 120.0)) << "stuck in " << ModeName(mode()) << " on the way to "
                                      << ModeName(s);
    }
    ASSERT_EQ(mode(), m);
  }

  MissionOptions options;
  std::unique_ptr<MissionLogic> logic;
  MissionInputs in;
  MissionOutput out;
  int64_t t = 1'000'000'000;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  std::vector<FakeObject> objects;
  std::vector<PeerState> peers;
  double battery_v = 24.0;
  bool follow = true;
  bool odometry = true;
  bool visible = true;
  bool paint_blocks_grip = false;
  int forced_contacts = -1;
  int contacts = 0;
  double z_bias = 0.0;          // the odometry's vertical error, m (the fake vehicle rests at 0)
  Eigen::Vector3d v_bias = Eigen::Vector3d::Zero();  // added to the odometry's velocity, m/s
  double hidden_below_m = 0.0;  // the camera loses the object when the gripper is this low
  double arena_min = -1e9;      // square arena for moving objects, m (default: unbounded)
  double arena_max = 1e9;
};

// ---- Idle, commands -----------------------------------------------------------------------------

TEST(MissionLogic, StartsIdleWithoutReference) {
  Sim sim;
  EXPECT_EQ(sim.Step().mode, Mode::kIdle);
  EXPECT_FALSE(sim.out.reference.valid);
  EXPECT_EQ(sim.out.gripper.magnet, MagnetCommand::kOff);
  EXPECT_FALSE(sim.out.claim.active);
}

TEST(MissionLogic, CommandsAreIdempotent) {
  Sim sim;
  sim.Step(Command::kLand);  // land while on the ground: no-op
  EXPECT_EQ(sim.mode(), Mode::kIdle);
  EXPECT_EQ(sim.logic->status().ignored_commands, 1);
  sim.Step(Command::kStart);
  EXPECT_EQ(sim.mode(), Mode::kTakeOff);
  const int64_t transitions = sim.logic->status().transitions_total;
  sim.Step(Command::kStart);  // take off while flying: no-op, not an error
  sim.Step(Command::kStart);
  EXPECT_EQ(sim.mode(), Mode::kTakeOff);
  EXPECT_EQ(sim.logic->status().ignored_commands, 3);
  EXPECT_EQ(sim.logic->status().transitions_total, transitions);
  sim.Step(Command::kLand);
  EXPECT_EQ(sim.mode(), Mode::kLand);
  sim.Step(Command::kLand);  // land while landing: no-op
  EXPECT_EQ(sim.mode(), Mode::kLand);
  EXPECT_EQ(sim.logic->status().ignored_commands, 4);
}

TEST(MissionLogic, StartRefusedOnLowBattery) {
  Sim sim;
  sim.battery_v = 20.5;
  sim.Step(Command::kStart);
  EXPECT_EQ(sim.mode(), Mode::kIdle);
  EXPECT_NE(sim.Last().reason.find("battery low"), std::string::npos);
}

TEST(MissionLogic, StartWaitsForThePreflightChecksWhenRequired) {
  MissionOptions o = Defaults();
  o.require_preflight = true;
  Sim sim(o);
  sim.Step();
  EXPECT_EQ(sim.logic->StartBlocker(), "pre-flight checks: no report");
  sim.Step(Command::kStart);
  EXPECT_EQ(sim.mode(), Mode::kIdle);
  EXPECT_EQ(sim.Last().reason, "start refused: pre-flight checks: no report");
  // A failing report: refused, naming its first failure and how many more.
  sim.in.has_preflight = true;
  sim.in.preflight = {sim.t + kTickNs, false, "imu: nothing for 1.0 s, needs >= 100 Hz", 3};
  sim.Step(Command::kStart);
  EXPECT_EQ(sim.mode(), Mode::kIdle);
  EXPECT_EQ(sim.Last().reason, "start refused: pre-flight checks: imu: nothing for 1.0 s, needs >= 100 Hz (and 2 more)");
  EXPECT_EQ(sim.logic->status().ignored_commands, 2);
  // An ok report that has gone stale does not count.
  sim.in.preflight = {sim.t + kTickNs, true, "", 0};
  sim.Step();
  EXPECT_EQ(sim.logic->StartBlocker(), "");
  for (int i = 0; i < 70; ++i) sim.Step();  // 3.5 s without a new report
  EXPECT_EQ(sim.logic->StartBlocker(), "pre-flight checks: report 3.50 s old");
  sim.Step(Command::kStart);
  EXPECT_EQ(sim.mode(), Mode::kIdle);
  // A fresh ok report: it takes off.
  sim.in.preflight = {sim.t + kTickNs, true, "", 0};
  sim.Step(Command::kStart);
  EXPECT_EQ(sim.mode(), Mode::kTakeOff);
  // Without require_preflight the reports change nothing (the negative control).
  Sim plain;
  plain.in.has_preflight = true;
  plain.in.preflight = {kTickNs, false, "imu: nothing", 1};
  plain.Step(Command::kStart);
  EXPECT_EQ(plain.mode(), Mode::kTakeOff);
}

// ---- TakeOff ------------------------------------------------------------------------------------

TEST(MissionLogic, TakeOffSuccess) {
  Sim sim;
  sim.Step(Command::kStart);
  ASSERT_TRUE(sim.RunUntil(Mode::kExplore, 30));
  EXPECT_EQ(sim.Last().from, Mode::kTakeOff);
  EXPECT_EQ(sim.Last().reason, "take-off altitude reached");
  EXPECT_NEAR(sim.p.z(), 10.0, 0.5);
}

TEST(MissionLogic, TakeOffTimeout) {
  Sim sim;
  sim.follow = false;  // motors never spin up
  sim.Step(Command::kStart);
  ASSERT_TRUE(sim.RunUntil(Mode::kLand, 40));
  EXPECT_EQ(sim.Last().reason, "take-off timeout");
}

TEST(MissionLogic, TakeOffLowBattery) {
  Sim sim;
  sim.Step(Command::kStart);
  sim.Run(2);
  sim.battery_v = 20.9;
  sim.Step();
  EXPECT_EQ(sim.mode(), Mode::kLand);
  EXPECT_NE(sim.Last().reason.find("battery low"), std::string::npos);
}

TEST(MissionLogic, TakeOffFailsOnStaleOdometry) {
  Sim sim;
  sim.Step(Command::kStart);
  sim.Run(1);
  sim.odometry = false;
  ASSERT_TRUE(sim.RunUntil(Mode::kLand, 2));
  EXPECT_EQ(sim.Last().reason, "odometry stale");
}

// ---- Explore ------------------------------------------------------------------------------------

TEST(MissionLogic, ExploreSweepsRegionThenLands) {
  Sim sim;
  sim.Step(Command::kStart);
  ASSERT_TRUE(sim.RunUntil(Mode::kLand, 200));
  EXPECT_EQ(sim.Last().from, Mode::kExplore);
  EXPECT_EQ(sim.Last().reason, "region done, no known objects");
  EXPECT_EQ(sim.logic->progress().next_index, sim.logic->status().sweep_waypoints);
  ASSERT_TRUE(sim.RunUntil(Mode::kLanded, 60));
  EXPECT_EQ(sim.Last().reason, "touchdown");
  EXPECT_FALSE(sim.Step().reference.valid);
}

TEST(MissionLogic, RepeatsTheSweepForConfiguredPasses) {
  MissionOptions o = Defaults();
  o.sweep_passes = 2;
  Sim sim(o);
  sim.Step(Command::kStart);
  ASSERT_TRUE(sim.RunUntil(Mode::kLand, 400));
  EXPECT_EQ(sim.Last().reason, "region done, no known objects");
  int passes = 0;
  for (const auto& t : sim.logic->status().recent_transitions) {
    passes += t.reason == "sweep pass 2 of 2";
  }
  EXPECT_EQ(passes, 1);
}

TEST(MissionLogic, ExploreTimeout) {
  MissionOptions o = Defaults();
  o.timeouts.explore_s = 5.0;
  Sim sim(o);
  sim.Step(Command::kStart);
  ASSERT_TRUE(sim.RunUntil(Mode::kLand, 60));
  EXPECT_EQ(sim.Last().reason, "explore timeout");
}

TEST(MissionLogic, ExploreLowBattery) {
  Sim sim;
  sim.Reach(Mode::kExplore);
  sim.objects.clear();
  sim.battery_v = 20.0;
  sim.Step();
  EXPECT_EQ(sim.mode(), Mode::kLand);
  EXPECT_NE(sim.Last().reason.find("battery low"), std::string::npos);
}

TEST(MissionLogic, ExploreSwitchesToServoOnDetection) {
  Sim sim;
  sim.Reach(Mode::kServo);
  EXPECT_EQ(sim.Last().from, Mode::kExplore);
  EXPECT_NE(sim.Last().reason.find("detected red object"), std::string::npos);
  EXPECT_TRUE(sim.out.claim.active);
  EXPECT_EQ(sim.out.claim.color, "red");
  EXPECT_TRUE(sim.logic->progress().has_resume_point);
}

// ---- Servo --------------------------------------------------------------------------------------

TEST(MissionLogic, ServoCentresThenGrasps) {
  Sim sim;
  sim.Reach(Mode::kGrasp);
  EXPECT_EQ(sim.Last().from, Mode::kServo);
  EXPECT_EQ(sim.Last().reason, "centred above the object");
  const Eigen::Vector3d g = sim.p + sim.options.servo.p_BG;
  EXPECT_TRUE(InBall(sim.options.servo, g, sim.objects[0].p));
  EXPECT_EQ(sim.out.gripper.magnet, MagnetCommand::kOn);  // magnet engaged in the ball
}

TEST(MissionLogic, ServoKeepsTheMavInTheCone) {
  Sim sim;
  sim.Reach(Mode::kServo);
  while (sim.mode() == Mode::kServo) {
    const Eigen::Vector3d ref_G = sim.out.reference.p_W + sim.options.servo.p_BG;
    const double dxy = (ref_G.head<2>() - sim.objects[0].p.head<2>()).norm();
    EXPECT_GE(ref_G.z() - sim.objects[0].p.z() + 1e-6,
              std::min(ConeMinHeight(sim.options.servo, dxy), 9.7 - sim.objects[0].p.z()));
    sim.Step();
  }
}

TEST(MissionLogic, ServoObjectLostReturnsToExploreAndResumes) {
  Sim sim;
  sim.Reach(Mode::kServo);
  const Eigen::Vector3d resume = sim.logic->progress().resume_W;
  sim.visible = false;
  // Unseen for less than servo_track_timeout_s (3 s): still servoing on the last estimate.
  EXPECT_FALSE(sim.RunUntil(Mode::kExplore, 2.5));
  ASSERT_TRUE(sim.RunUntil(Mode::kExplore, 1.0));
  EXPECT_EQ(sim.Last().reason, "object lost while servoing");
  EXPECT_EQ(sim.logic->status().grasp_failures, 1);
  // The sweep resumes at the break-off point first.
  sim.Step();
  EXPECT_TRUE(sim.logic->progress().has_resume_point);
  const Eigen::Vector3d to_resume = resume - sim.p;
  EXPECT_GT((sim.out.reference.p_W - sim.p).normalized().dot(to_resume.normalized()), 0.9);
}

TEST(MissionLogic, DescentStartsOnlyOnAFreshDetection) {
  Sim sim;
  sim.Reach(Mode::kServo);
  // Out of view (still within servo_track_timeout_s): the MAV keeps centring on the prediction
  // but does not start the descent on it.
  sim.visible = false;
  EXPECT_FALSE(sim.RunUntil(Mode::kGrasp, 2.5));
  EXPECT_EQ(sim.mode(), Mode::kServo);
  sim.visible = true;
  EXPECT_TRUE(sim.RunUntil(Mode::kGrasp, 5.0));
}

TEST(MissionLogic, RecoverRetriesBelowTheSweepAltitudeWhenTheTargetIsInView) {
  Sim sim;
  sim.Reach(Mode::kGrasp);
  sim.visible = false;
  ASSERT_TRUE(sim.RunUntil(Mode::kRecover, 5));
  sim.visible = true;
  ASSERT_TRUE(sim.RunUntil(Mode::kServo, 20));
  EXPECT_EQ(sim.Last().reason, "retry (attempt 2)");
  // Retried on the way up, well below the 8 m sweep altitude.
  EXPECT_LT(sim.p.z(), sim.options.takeoff_altitude_m - 2.0);
  EXPECT_GE(sim.p.z(), sim.options.recover_retry_altitude_m - sim.options.waypoint_tolerance_m);
}

TEST(MissionLogic, ServoTimeout) {
  MissionOptions o = Defaults();
  o.timeouts.servo_s = 3.0;
  Sim sim(o);
  sim.Reach(Mode::kServo);
  sim.follow = false;  // never centres
  ASSERT_TRUE(sim.RunUntil(Mode::kExplore, 5));
  EXPECT_EQ(sim.Last().reason, "servo timeout");
}

TEST(MissionLogic, ServoLowBattery) {
  Sim sim;
  sim.Reach(Mode::kServo);
  sim.battery_v = 20.0;
  sim.Step();
  EXPECT_EQ(sim.mode(), Mode::kLand);
  EXPECT_FALSE(sim.out.claim.active);
}

// ---- Grasp --------------------------------------------------------------------------------------

TEST(MissionLogic, GraspContactGoesToVerifyAndRemagnetises) {
  Sim sim;
  sim.Reach(Mode::kGrasp);
  const uint32_t pulses_at_start = sim.out.gripper.pulse_seq;
  const int64_t t0 = sim.t;
  ASSERT_TRUE(sim.RunUntil(Mode::kVerifyGrasp, 20));
  EXPECT_NE(sim.Last().reason.find("contact"), std::string::npos);
  const double descent_s = static_cast<double>(sim.t - t0) * 1e-9;
  EXPECT_GE(sim.out.gripper.pulse_seq - pulses_at_start,
            static_cast<uint32_t>(descent_s / sim.options.servo.remagnetize_period_s) - 1);
  EXPECT_EQ(sim.out.gripper.magnet, MagnetCommand::kOn);
}

TEST(MissionLogic, LostObjectMidDescentAbortsCleanly) {
  Sim sim;
  sim.Reach(Mode::kGrasp);
  sim.Run(1.0);
  ASSERT_EQ(sim.mode(), Mode::kGrasp);
  const uint32_t pulses = sim.out.gripper.pulse_seq;
  sim.visible = false;
  ASSERT_TRUE(sim.RunUntil(Mode::kRecover, 3));
  EXPECT_EQ(sim.Last().reason, "object lost during descent");
  // Clean abort: magnet switched off with a pulse, claim withdrawn, climbing back.
  EXPECT_EQ(sim.out.gripper.magnet, MagnetCommand::kOff);
  EXPECT_GT(sim.out.gripper.pulse_seq, pulses);
  EXPECT_FALSE(sim.out.claim.active);
  EXPECT_GT(sim.out.reference.v_W.z(), 0.0);
  EXPECT_EQ(sim.logic->status().grasp_failures, 1);
  // Object still invisible at the sweep altitude: back to exploring.
  ASSERT_TRUE(sim.RunUntil(Mode::kExplore, 20));
  EXPECT_EQ(sim.Last().reason, "giving up the object");
}

TEST(MissionLogic, GraspContinuesWhenTheGripperHidesTheObject) {
  Sim sim;
  sim.hidden_below_m = 0.5;  // below 0.5 m the object is out of the camera's view
  sim.Reach(Mode::kGrasp);
  ASSERT_TRUE(sim.RunUntil(Mode::kVerifyGrasp, 20));
  EXPECT_EQ(sim.logic->status().grasp_failures, 0);
  // But a loss higher up still aborts.
  Sim high;
  high.hidden_below_m = 1.2;  // above blind_height_m = 0.7
  high.Reach(Mode::kGrasp);
  ASSERT_TRUE(high.RunUntil(Mode::kRecover, 20));
  EXPECT_EQ(high.Last().reason, "object lost during descent");
}

TEST(MissionLogic, GraspTimeout) {
  MissionOptions o = Defaults();
  o.timeouts.grasp_s = 2.0;
  Sim sim(o);
  sim.Reach(Mode::kGrasp);
  sim.follow = false;
  ASSERT_TRUE(sim.RunUntil(Mode::kRecover, 4));
  EXPECT_EQ(sim.Last().reason, "grasp timeout");
}

TEST(MissionLogic, GraspNoContactAtBottom) {
  Sim sim;
  sim.Reach(Mode::kGrasp);
  sim.forced_contacts = 0;  // Hall sensors never fire
  sim.paint_blocks_grip = true;
  ASSERT_TRUE(sim.RunUntil(Mode::kRecover, 15));
  EXPECT_EQ(sim.Last().reason, "no contact at the bottom of the descent");
}

TEST(MissionLogic, GraspLowBatteryLandsWithMagnetOff) {
  Sim sim;
  sim.Reach(Mode::kGrasp);
  sim.battery_v = 20.0;
  sim.Step();
  EXPECT_EQ(sim.mode(), Mode::kLand);
  EXPECT_EQ(sim.out.gripper.magnet, MagnetCommand::kOff);
}

// ---- VerifyGrasp --------------------------------------------------------------------------------

TEST(MissionLogic, VerifySuccess) {
  Sim sim;
  sim.Reach(Mode::kDeliver);
  EXPECT_EQ(sim.Last().from, Mode::kVerifyGrasp);
  EXPECT_EQ(sim.Last().reason, "grasp verified");
  EXPECT_TRUE(sim.objects[0].attached);
  EXPECT_TRUE(sim.out.claim.active);
  EXPECT_TRUE(sim.out.claim.carrying);
}

TEST(MissionLogic, VerifyGraspLostGoesToRecover) {
  Sim sim;
  sim.paint_blocks_grip = true;  // contact when pressed, but the magnet does not hold
  sim.Reach(Mode::kVerifyGrasp);
  ASSERT_TRUE(sim.RunUntil(Mode::kRecover, 5));
  EXPECT_EQ(sim.Last().reason, "grasp lost while verifying");
}

TEST(MissionLogic, VerifyTimeout) {
  MissionOptions o = Defaults();
  o.timeouts.verify_s = 2.0;
  Sim sim(o);
  sim.Reach(Mode::kVerifyGrasp);
  sim.follow = false;
  sim.forced_contacts = 4;
  ASSERT_TRUE(sim.RunUntil(Mode::kRecover, 4));
  EXPECT_EQ(sim.Last().reason, "verify timeout");
}

TEST(MissionLogic, VerifyIgnoresLowBatteryButNotCritical) {
  Sim sim;
  sim.Reach(Mode::kVerifyGrasp);
  sim.battery_v = 20.5;  // low: keep delivering
  sim.Step();
  EXPECT_EQ(sim.mode(), Mode::kVerifyGrasp);
  sim.battery_v = 19.0;  // critical: land even while delivering
  sim.Step();
  EXPECT_EQ(sim.mode(), Mode::kLand);
  EXPECT_NE(sim.Last().reason.find("battery critical"), std::string::npos);
}

// ---- Deliver ------------------------------------------------------------------------------------

TEST(MissionLogic, DeliverReachesDropBox) {
  Sim sim;
  sim.Reach(Mode::kRelease);
  EXPECT_EQ(sim.Last().reason, "above the drop box");
  const Eigen::Vector3d g = sim.p + sim.options.servo.p_BG;
  EXPECT_LT((g.head<2>() - sim.options.drop_box_W.head<2>()).norm(), 0.6);
  EXPECT_NEAR(g.z(), sim.options.drop_box_W.z() + sim.options.drop_height_m, 0.6);
}

// The release waits for a calm vehicle: at the point but still moving (here: the odometry says
// so), no release; the predicted landing point (position + velocity x fall time) must be inside the
// box by release_inset_m even when the speed limit allows the speed.
TEST(MissionLogic, ReleasesOnlyWhenSlowAndTheObjectWouldLandInsideTheBox) {
  auto releases = [](double max_speed_mps, double vx_mps) {
    MissionOptions o = Defaults();
    o.release_max_speed_mps = max_speed_mps;
    Sim sim(o);
    sim.Reach(Mode::kDeliver);
    sim.v_bias = Eigen::Vector3d(vx_mps, 0, 0);
    // Time to reach the point and settle there (the fake vehicle follows the reference).
    if (sim.RunUntil(Mode::kRelease, 40.0)) return true;
    EXPECT_EQ(sim.mode(), Mode::kDeliver);
    EXPECT_LT((sim.p.head<2>() - sim.options.drop_box_W.head<2>()).norm(), 0.1);  // at the point
    sim.v_bias.setZero();
    EXPECT_TRUE(sim.RunUntil(Mode::kRelease, 0.2));  // calm: released at once
    return false;
  };
  EXPECT_TRUE(releases(0.3, 0.0));
  EXPECT_TRUE(releases(0.3, 0.25));
  EXPECT_FALSE(releases(0.3, 1.0));   // too fast
  EXPECT_TRUE(releases(5.0, 1.0));    // allowed; lands 0.64 m off centre, inside by 0.86 m
  EXPECT_FALSE(releases(5.0, 3.0));   // allowed speed, but it would land 1.9 m off: outside
  EXPECT_FALSE(releases(5.0, -2.0));  // 1.28 m off: inside the 1.5 m wall, not by 0.3 m
}

TEST(MissionLogic, DeliverObjectDropped) {
  Sim sim;
  sim.Reach(Mode::kDeliver);
  sim.Run(1.0);
  sim.objects[0].attached = false;  // falls off
  sim.objects[0].p.z() = 0.1;
  ASSERT_TRUE(sim.RunUntil(Mode::kExplore, 2));
  EXPECT_EQ(sim.Last().reason, "object dropped in transit");
  EXPECT_EQ(sim.out.gripper.magnet, MagnetCommand::kOff);
}

TEST(MissionLogic, DeliverTimeout) {
  MissionOptions o = Defaults();
  o.timeouts.deliver_s = 2.0;
  Sim sim(o);
  sim.Reach(Mode::kDeliver);
  sim.follow = false;
  ASSERT_TRUE(sim.RunUntil(Mode::kLand, 4));
  EXPECT_EQ(sim.Last().reason, "deliver timeout");
}

TEST(MissionLogic, DeliverContinuesOnLowBatteryThenLands) {
  Sim sim;
  sim.Reach(Mode::kDeliver);
  sim.battery_v = 20.5;
  ASSERT_TRUE(sim.RunUntil(Mode::kRelease, 60));  // delivering: not landing yet
  ASSERT_TRUE(sim.RunUntil(Mode::kLand, 5));
  EXPECT_NE(sim.Last().reason.find("released; battery low"), std::string::npos);
  EXPECT_EQ(sim.logic->status().objects_delivered, 1);
}

// The sweep flies at the cruise speed (the camera searches); the delivery and the way back to
// where the sweep broke off at the transit speed.
TEST(MissionLogic, TransitFlightsUseTheTransitSpeedAndTheSweepTheCruiseSpeed) {
  MissionOptions o = Defaults();
  o.cruise_speed_mps = 2.0;
  o.transit_speed_mps = 4.0;
  Sim sim(o);
  sim.objects.push_back(FakeObject{Eigen::Vector3d(16, 14, 0.1)});
  auto horizontal = [&] { return sim.out.reference.v_W.head<2>().norm(); };
  double sweep = 0, deliver = 0, back = 0;
  sim.Step(Command::kStart);
  ASSERT_TRUE(sim.RunUntil(Mode::kExplore, 60));
  while (sim.Step().mode == Mode::kExplore) sweep = std::max(sweep, horizontal());
  ASSERT_TRUE(sim.RunUntil(Mode::kDeliver, 120));
  while (sim.Step().mode == Mode::kDeliver) deliver = std::max(deliver, horizontal());
  ASSERT_TRUE(sim.RunUntil(Mode::kExplore, 10));
  EXPECT_EQ(sim.Last().reason, "released into the drop box");
  for (int i = 0; i < 400 && sim.logic->status().objects_delivered == 1; ++i) {
    sim.Step();
    if (sim.mode() == Mode::kExplore) back = std::max(back, horizontal());
    if (back > 0 && horizontal() < 0.05) break;  // at the break-off point
  }
  EXPECT_GT(sweep, 1.5);
  EXPECT_LE(sweep, 2.0 + 1e-9) << "the sweep searches at the cruise speed";
  EXPECT_GT(deliver, 3.5) << "the delivery transits at the transit speed";
  EXPECT_LE(deliver, 4.0 + 1e-9);
  EXPECT_GT(back, 3.5) << "back to where the sweep broke off at the transit speed";
  // Without a transit speed (0), every flight is at the cruise speed.
  o.transit_speed_mps = 0.0;
  Sim same(o);
  same.objects.push_back(FakeObject{Eigen::Vector3d(16, 14, 0.1)});
  same.Reach(Mode::kDeliver);
  double max_speed = 0;
  while (same.Step().mode == Mode::kDeliver) {
    max_speed = std::max(max_speed, same.out.reference.v_W.head<2>().norm());
  }
  EXPECT_LE(max_speed, 2.0 + 1e-9);
  o.transit_speed_mps = -1.0;
  std::string error;
  EXPECT_EQ(MissionLogic::Create(o, SmallPlan(), nullptr, &error), nullptr);
  EXPECT_NE(error.find("transit_speed_mps"), std::string::npos) << error;
}

// ---- Release ------------------------------------------------------------------------------------

TEST(MissionLogic, ReleaseDeliversAndExploresAgain) {
  Sim sim;
  sim.Reach(Mode::kRelease);
  EXPECT_EQ(sim.out.gripper.magnet, MagnetCommand::kOff);
  ASSERT_TRUE(sim.RunUntil(Mode::kExplore, 5));
  EXPECT_EQ(sim.Last().reason, "released into the drop box");
  EXPECT_TRUE(sim.objects[0].delivered);
  EXPECT_EQ(sim.logic->status().objects_delivered, 1);
  EXPECT_FALSE(sim.out.claim.active);
  // The delivered object (in the box) is never a candidate again; the sweep finishes and lands.
  ASSERT_TRUE(sim.RunUntil(Mode::kLand, 200));
  EXPECT_EQ(sim.Last().reason, "region done, no known objects");
}

TEST(MissionLogic, ReleaseFailsWhenObjectStuck) {
  Sim sim;
  sim.Reach(Mode::kRelease);
  sim.forced_contacts = 4;
  const uint32_t pulses = sim.out.gripper.pulse_seq;
  ASSERT_TRUE(sim.RunUntil(Mode::kLand, 5));
  EXPECT_EQ(sim.Last().reason, "release failed: object still attached");
  EXPECT_EQ(sim.out.gripper.pulse_seq - pulses,
            static_cast<uint32_t>(sim.options.release_retries));
}

TEST(MissionLogic, ReleaseTimeout) {
  MissionOptions o = Defaults();
  o.release_wait_s = 5.0;
  o.timeouts.release_s = 2.0;
  Sim sim(o);
  sim.Reach(Mode::kRelease);
  ASSERT_TRUE(sim.RunUntil(Mode::kLand, 3));
  EXPECT_EQ(sim.Last().reason, "release timeout");
}

// ---- Recover, retries and blacklist -------------------------------------------------------------

TEST(MissionLogic, FailedGraspRetriesThenBlacklists) {
  MissionOptions o = Defaults();
  o.blacklist_retry_rounds = 0;
  Sim sim(o);
  sim.paint_blocks_grip = true;
  sim.Reach(Mode::kVerifyGrasp);
  // Attempt 1 fails in verify; attempts 2 and 3 are retries from Recover.
  for (int attempt = 1; attempt <= 2; ++attempt) {
    ASSERT_TRUE(sim.RunUntil(Mode::kRecover, 30)) << attempt;
    ASSERT_TRUE(sim.RunUntil(Mode::kServo, 30)) << attempt;
    EXPECT_EQ(sim.Last().reason, "retry (attempt " + std::to_string(attempt + 1) + ")");
  }
  ASSERT_TRUE(sim.RunUntil(Mode::kRecover, 60));
  ASSERT_TRUE(sim.RunUntil(Mode::kExplore, 30));
  EXPECT_EQ(sim.Last().reason, "object blacklisted after 3 failures");
  EXPECT_EQ(sim.logic->status().grasp_failures, 3);
  EXPECT_EQ(sim.out.status.objects_blacklisted, 1);
  // Still visible, but never selected again: the sweep completes and the agent lands.
  ASSERT_TRUE(sim.RunUntil(Mode::kLand, 200));
  EXPECT_EQ(sim.Last().reason, "region done, no known objects");
  const int64_t blacklisted_at = sim.t;
  for (const auto& t : sim.logic->status().recent_transitions) {
    if (t.stamp_ns > blacklisted_at && t.from == Mode::kExplore) {
      EXPECT_NE(t.to, Mode::kServo);
    }
  }
}

TEST(MissionLogic, BlacklistedObjectsGetAnotherRoundWhenTheSweepIsDone) {
  Sim sim;  // blacklist_retry_rounds = 1
  sim.paint_blocks_grip = true;
  sim.Reach(Mode::kVerifyGrasp);
  ASSERT_TRUE(sim.RunUntil(Mode::kExplore, 400));
  ASSERT_EQ(sim.Last().reason, "object blacklisted after 3 failures");
  // The sweep finishes; instead of landing, the object is pardoned and attempted again.
  ASSERT_TRUE(sim.RunUntil(Mode::kServo, 400));
  bool pardoned = false;
  for (const auto& t : sim.logic->status().recent_transitions) {
    pardoned |= t.reason == "retrying 1 blacklisted object(s), round 1 of 1";
  }
  EXPECT_TRUE(pardoned);
  EXPECT_EQ(sim.out.status.objects_blacklisted, 0);
  // Three more failures blacklist it for good: then the agent lands.
  ASSERT_TRUE(sim.RunUntil(Mode::kLand, 600));
  EXPECT_EQ(sim.Last().reason, "region done, no known objects");
  EXPECT_EQ(sim.logic->status().grasp_failures, 6);
  EXPECT_EQ(sim.out.status.objects_blacklisted, 1);
}

TEST(MissionLogic, ARetriedObjectNotWhereItWasGetsAnotherSweep) {
  Sim sim;
  sim.paint_blocks_grip = true;
  sim.Reach(Mode::kVerifyGrasp);
  ASSERT_TRUE(sim.RunUntil(Mode::kExplore, 400));
  ASSERT_EQ(sim.Last().reason, "object blacklisted after 3 failures");
  sim.visible = false;  // it has moved away: the revisit finds nothing where it was
  std::vector<std::string> events;
  int64_t seen_total = sim.logic->status().transitions_total;
  for (int i = 0; i < static_cast<int>(900.0 / kTickS) && sim.mode() != Mode::kLand; ++i) {
    sim.Step();
    if (sim.logic->status().transitions_total != seen_total) {
      seen_total = sim.logic->status().transitions_total;
      events.push_back(sim.Last().reason);
    }
  }
  ASSERT_EQ(sim.mode(), Mode::kLand);
  const auto has = [&](const std::string& r) {
    return std::find(events.begin(), events.end(), r) != events.end();
  };
  EXPECT_TRUE(has("retrying 1 blacklisted object(s), round 1 of 1"));
  EXPECT_TRUE(has("sweeping again: 1 retried object(s) not where they were"));
  EXPECT_EQ(events.back(), "region done, no known objects");
}

TEST(MissionLogic, RecoverTimeout) {
  MissionOptions o = Defaults();
  o.timeouts.recover_s = 2.0;
  Sim sim(o);
  sim.Reach(Mode::kGrasp);
  sim.visible = false;
  ASSERT_TRUE(sim.RunUntil(Mode::kRecover, 3));
  sim.follow = false;
  ASSERT_TRUE(sim.RunUntil(Mode::kExplore, 3));
  EXPECT_EQ(sim.Last().reason, "recover timeout");
}

TEST(MissionLogic, RecoverLowBattery) {
  Sim sim;
  sim.Reach(Mode::kGrasp);
  sim.visible = false;
  ASSERT_TRUE(sim.RunUntil(Mode::kRecover, 3));
  sim.battery_v = 20.0;
  sim.Step();
  EXPECT_EQ(sim.mode(), Mode::kLand);
}

// ---- Land ---------------------------------------------------------------------------------------

TEST(MissionLogic, LandTimeout) {
  MissionOptions o = Defaults();
  o.timeouts.land_s = 2.0;
  Sim sim(o);
  sim.Reach(Mode::kExplore);
  sim.Step(Command::kLand);
  ASSERT_EQ(sim.mode(), Mode::kLand);
  EXPECT_EQ(sim.Last().reason, "land command");
  sim.follow = false;
  ASSERT_TRUE(sim.RunUntil(Mode::kLanded, 3));
  EXPECT_EQ(sim.Last().reason, "land timeout");
  // Start again from Landed (on the ground).
  sim.p.z() = 0.0;
  sim.follow = true;
  sim.Step(Command::kStart);
  EXPECT_EQ(sim.mode(), Mode::kTakeOff);
}

// A landing descends at land_fast_speed_mps down to land_slow_height_m over the ground, then at
// land_speed_mps; without a fast speed (0) at land_speed_mps all the way.
TEST(MissionLogic, LandingIsFastHighAndSlowNearTheGround) {
  auto land = [](double fast, double* high_vz, double* low_vz) {
    MissionOptions o = Defaults();
    o.land_fast_speed_mps = fast;
    o.land_slow_height_m = 2.0;
    Sim sim(o);
    sim.Reach(Mode::kExplore);
    sim.Step(Command::kLand);
    EXPECT_EQ(sim.mode(), Mode::kLand);
    double t = 0;
    *high_vz = *low_vz = 0;
    while (sim.mode() == Mode::kLand && t < 60) {
      sim.Step();
      t += kTickS;
      const double vz = sim.out.reference.v_W.z();
      if (sim.out.reference.p_W.z() > 3.0) *high_vz = std::min(*high_vz, vz);
      if (sim.out.reference.p_W.z() < 1.5 && sim.out.reference.p_W.z() > 0.1) *low_vz = std::min(*low_vz, vz);
    }
    EXPECT_EQ(sim.mode(), Mode::kLanded);
    return t;
  };
  double high = 0, low = 0;
  const double slow_s = land(0.0, &high, &low);
  EXPECT_DOUBLE_EQ(high, -0.5);
  EXPECT_DOUBLE_EQ(low, -0.5);
  const double fast_s = land(1.5, &high, &low);
  EXPECT_DOUBLE_EQ(high, -1.5) << "fast while high";
  EXPECT_DOUBLE_EQ(low, -0.5) << "slow near the ground";
  // From 10 m: 8 m at 1.5 m/s and 2 m at 0.5 m/s instead of 10 m at 0.5 m/s.
  EXPECT_LT(fast_s, slow_s - 10.0) << fast_s << " s vs " << slow_s << " s";
  MissionOptions bad = Defaults();
  bad.land_fast_speed_mps = 4.0;
  std::string error;
  EXPECT_EQ(MissionLogic::Create(bad, SmallPlan(), nullptr, &error), nullptr);
  EXPECT_NE(error.find("land_fast_speed_mps"), std::string::npos) << error;
}

// A vehicle resting on its gear whose odometry reads a few centimetres high is landed by the
// default landed_height_m; with the threshold at the resting height it would never be.
TEST(MissionLogic, ALandedVehicleWithAHighHeightEstimateCountsAsLanded) {
  auto land = [](double landed_height_m) {
    MissionOptions o = Defaults();
    o.landed_height_m = landed_height_m;
    o.timeouts.land_s = 40.0;
    Sim sim(o);
    sim.z_bias = 0.25;  // resting at 0.2 m, estimated 0.45 m: here, resting at 0, read 0.25 m
    sim.Reach(Mode::kExplore);
    sim.Step(Command::kLand);
    EXPECT_TRUE(sim.RunUntil(Mode::kLanded, 60));
    return sim.Last().reason;
  };
  EXPECT_EQ(land(MissionOptions().landed_height_m), "touchdown");
  EXPECT_EQ(land(0.2), "land timeout") << "negative control: the threshold below the estimate";
}

TEST(MissionLogic, LandsWithTheObjectAndReleasesOnTheGround) {
  Sim sim;
  sim.Reach(Mode::kDeliver);
  sim.battery_v = 19.0;  // critical
  sim.Step();
  ASSERT_EQ(sim.mode(), Mode::kLand);
  EXPECT_EQ(sim.out.gripper.magnet, MagnetCommand::kOn);  // not dropped from the air
  ASSERT_TRUE(sim.RunUntil(Mode::kLanded, 60));
  EXPECT_EQ(sim.out.gripper.magnet, MagnetCommand::kOff);
  EXPECT_EQ(sim.out.gripper.action, GripperAction::kDemagnetize);
}

TEST(MissionLogic, LandCommandOverridesDelivery) {
  Sim sim;
  sim.Reach(Mode::kDeliver);
  sim.Step(Command::kLand);
  EXPECT_EQ(sim.mode(), Mode::kLand);
  ASSERT_TRUE(sim.RunUntil(Mode::kLanded, 60));
}

// ---- Claims between two agents ------------------------------------------------------------------

PeerState AsPeer(const std::string& id, const Sim& sim) {
  PeerState p;
  p.agent_id = id;
  p.stamp_ns = sim.t;
  p.p_WB = sim.p;
  p.claim = sim.out.claim;
  return p;
}

// Two agents start on either side of one object and both claim it in the same tick; after one
// exchange of AgentState exactly one keeps it. Returns the winner's id.
std::string Conflict(const Eigen::Vector3d& p1, const Eigen::Vector3d& p2) {
  MissionOptions o1 = Defaults();
  MissionOptions o2 = Defaults();
  o2.agent_id = "mav2";
  Sim a(o1), b(o2);
  a.objects.push_back(FakeObject{Eigen::Vector3d(4, 8, 0.1)});
  b.objects = a.objects;
  a.p = p1;
  b.p = p2;
  a.Step(Command::kStart);
  b.Step(Command::kStart);
  bool both_claimed = false;
  for (int i = 0; i < 2000 && a.mode() != Mode::kVerifyGrasp && b.mode() != Mode::kVerifyGrasp;
       ++i) {
    a.peers = {AsPeer("mav2", b)};
    b.peers = {AsPeer("mav1", a)};
    a.Step();
    b.Step();
    both_claimed = both_claimed || (a.out.claim.active && b.out.claim.active);
    EXPECT_FALSE(a.mode() == Mode::kGrasp && b.mode() == Mode::kGrasp);
  }
  EXPECT_TRUE(both_claimed);
  EXPECT_EQ(a.logic->status().yields + b.logic->status().yields, 1);
  if (a.mode() == Mode::kVerifyGrasp) {
    EXPECT_EQ(a.logic->status().yields, 0);
    EXPECT_NE(b.mode(), Mode::kGrasp);
    return "mav1";
  }
  if (b.mode() == Mode::kVerifyGrasp) {
    EXPECT_EQ(b.logic->status().yields, 0);
    EXPECT_NE(a.mode(), Mode::kGrasp);
    return "mav2";
  }
  return "";
}

TEST(MissionLogic, TwoAgentsResolveAClaimConflict) {
  // mav2 is closer (1.5 m vs 2 m): mav1 gives the object up.
  EXPECT_EQ(Conflict({4, 10, 0}, {4, 6.5, 0}), "mav2");
  // mav1 is closer.
  EXPECT_EQ(Conflict({4, 9.0, 0}, {4, 6.0, 0}), "mav1");
  // Equal distance: the tie goes to the smaller id, mav1.
  EXPECT_EQ(Conflict({4, 10, 0}, {4, 6, 0}), "mav1");
}

TEST(MissionLogic, YieldsWhileServoingToBetterClaim) {
  Sim sim;
  sim.Reach(Mode::kServo);
  Claim theirs = sim.out.claim;
  theirs.priority = 0.0;  // a peer right above it
  PeerState peer;
  peer.agent_id = "mav3";
  peer.stamp_ns = sim.t;
  peer.p_WB = theirs.p_WO + Eigen::Vector3d(0, 0, 3);  // where it says it is (ClaimJudge checks)
  peer.claim = theirs;
  sim.peers = {peer};
  sim.peers[0].stamp_ns = sim.t + kTickNs;
  sim.Step();
  EXPECT_EQ(sim.mode(), Mode::kExplore);
  EXPECT_EQ(sim.Last().reason, "yield to mav3's claim");
  EXPECT_EQ(sim.logic->status().yields, 1);
  EXPECT_FALSE(sim.out.claim.active);
  // While the peer's claim stands, the object is not taken up again.
  for (int i = 0; i < 40; ++i) {
    sim.peers[0].stamp_ns = sim.t + kTickNs;
    sim.Step();
    EXPECT_EQ(sim.mode(), Mode::kExplore);
  }
}

// Its sweep done, an agent that yielded an object to a peer's claim hovers instead of landing;
// when the peer goes quiet (it failed, or never meant it), the agent picks the object itself.
TEST(MissionLogic, WaitsForAnObjectItYieldedThenPicksItWhenTheClaimEnds) {
  Sim sim;
  sim.Reach(Mode::kServo);
  PeerState peer;
  peer.agent_id = "mav3";
  peer.claim = sim.out.claim;
  peer.claim.priority = 0.0;
  peer.p_WB = peer.claim.p_WO + Eigen::Vector3d(0, 0, 3);  // right above it, where it says
  bool waited = false;
  for (int i = 0; i < static_cast<int>(200 / kTickS) && sim.mode() != Mode::kLand; ++i) {
    peer.stamp_ns = sim.t + kTickNs;
    sim.peers = {peer};
    sim.Step();
    waited = waited || sim.Last().reason == "sweep done: waiting for 1 object(s) other agents claimed";
    if (waited) break;
  }
  ASSERT_TRUE(waited) << sim.Last().reason;
  // While the claim stands (and counts), it hovers out of the peer's way: at the sweep altitude,
  // wait_clearance_m from the claimed object (not above it, where it blocked the peer's climb).
  Eigen::Vector3d at = Eigen::Vector3d::Zero();
  for (int i = 0; i < static_cast<int>(20 / kTickS); ++i) {
    peer.stamp_ns = sim.t + kTickNs;
    sim.peers = {peer};
    sim.Step();
    if (i == static_cast<int>(10 / kTickS)) at = sim.p;
  }
  EXPECT_EQ(sim.mode(), Mode::kExplore);
  EXPECT_LT((sim.p - at).norm(), 0.05);  // settled
  EXPECT_NEAR((sim.p - peer.claim.p_WO).head<2>().norm(), sim.options.wait_clearance_m, 0.1);
  EXPECT_NEAR(sim.p.z(), sim.options.takeoff_altitude_m, 0.1);
  // The peer falls silent: the yield runs out, the agent revisits the object and delivers it.
  sim.peers.clear();
  ASSERT_TRUE(sim.RunUntil(Mode::kDeliver, 120)) << sim.Last().reason;
  ASSERT_TRUE(sim.RunUntil(Mode::kLanded, 400)) << sim.Last().reason;
  EXPECT_TRUE(sim.objects[0].delivered);
}

// ---- Moving objects -----------------------------------------------------------------------------

void PickMoving(double speed_mps) {
  Sim sim;
  sim.Step(Command::kStart);
  ASSERT_TRUE(sim.RunUntil(Mode::kExplore, 30));
  // The object drives into view, crossing the sweep.
  FakeObject o{Eigen::Vector3d(sim.p.x() - 3, sim.p.y() + 3, 0.1)};
  o.v = Eigen::Vector3d(speed_mps, 0, 0);
  sim.objects.push_back(o);
  sim.Reach(Mode::kVerifyGrasp);
  EXPECT_TRUE(sim.objects[0].attached) << speed_mps;
  ASSERT_TRUE(sim.RunUntil(Mode::kDeliver, 10));
}

TEST(MissionLogic, InterceptsObjectMovingAt1kmh) { PickMoving(1.0 / 3.6); }
TEST(MissionLogic, InterceptsObjectMovingAt5kmh) { PickMoving(5.0 / 3.6); }

// ---- Pick-ups next to mapped obstacles ---------------------------------------------------------

// A 10 m box 0.3 m beside a static disc: the descent would enter the obstacle clearance, so the
// disc is blacklisted with the reason in the transition log and never descended on.
TEST(MissionLogic, StaticObjectNextToAnObstacleIsBlacklistedWithItsReason) {
  Sim sim;
  sim.logic->SetStaticObstacles({{Eigen::Vector3d(4.3, 7.0, 0.0), Eigen::Vector3d(5.3, 9.0, 10.0)}});
  sim.objects.push_back(FakeObject{Eigen::Vector3d(4, 8, 0.1)});
  EXPECT_NEAR(sim.logic->DescentClearance(sim.objects[0].p), 0.3, 1e-9);
  sim.Step(Command::kStart);
  bool noted = false;
  for (int i = 0; i < static_cast<int>(300 / kTickS) && sim.mode() != Mode::kLanded; ++i) {
    sim.Step();
    ASSERT_NE(sim.mode(), Mode::kGrasp);
    for (const auto& t : sim.logic->status().recent_transitions) {
      noted = noted || t.reason.find("blacklisted: its descent passes 0.3 m from an obstacle "
                                     "(1.1 m needed)") != std::string::npos;
    }
  }
  EXPECT_TRUE(noted);
  EXPECT_GE(sim.logic->status().objects_blacklisted, 1);
  EXPECT_FALSE(sim.objects[0].attached);
}

// A disc driving along a box's wall is followed at the servo height, not descended on, and picked
// once it has left the clearance.
TEST(MissionLogic, MovingObjectNextToAnObstacleIsFollowedThenPickedWhenClear) {
  Sim sim;
  const common::Aabb wall{Eigen::Vector3d(3.5, 4.0, 0.0), Eigen::Vector3d(4.5, 9.0, 10.0)};
  sim.logic->SetStaticObstacles({wall});
  FakeObject o{Eigen::Vector3d(5.0, 4.5, 0.1)};
  o.v = Eigen::Vector3d(0.0, 0.3, 0.0);
  sim.objects.push_back(o);
  sim.Step(Command::kStart);
  ASSERT_TRUE(sim.RunUntil(Mode::kServo, 200));
  bool followed_while_blocked = false;
  for (int i = 0; i < static_cast<int>(60 / kTickS) && sim.mode() == Mode::kServo; ++i) {
    sim.Step();
    const bool blocked = sim.logic->DescentClearance(sim.objects[0].p) < 1.1;
    if (blocked && sim.mode() == Mode::kServo) followed_while_blocked = true;
    if (sim.mode() == Mode::kGrasp) {
      EXPECT_FALSE(blocked) << sim.objects[0].p.transpose();
    }
  }
  EXPECT_TRUE(followed_while_blocked);
  ASSERT_EQ(sim.mode(), Mode::kGrasp);
  ASSERT_TRUE(sim.RunUntil(Mode::kVerifyGrasp, 30));
  EXPECT_TRUE(sim.objects[0].attached);
}

// One that stays beside the obstacle is given up after blocked_follow_s (a failed attempt).
TEST(MissionLogic, MovingObjectThatStaysNextToAnObstacleIsGivenUp) {
  Sim sim;
  sim.logic->SetStaticObstacles({{Eigen::Vector3d(3.5, 0.0, 0.0), Eigen::Vector3d(4.5, 40.0, 10.0)}});
  FakeObject o{Eigen::Vector3d(5.0, 4.0, 0.1)};
  o.v = Eigen::Vector3d(0.0, 0.15, 0.0);
  sim.objects.push_back(o);
  sim.Step(Command::kStart);
  ASSERT_TRUE(sim.RunUntil(Mode::kServo, 200));
  ASSERT_TRUE(sim.RunUntil(Mode::kExplore, sim.options.blocked_follow_s + 2.0));
  EXPECT_EQ(sim.Last().reason, "object stayed next to an obstacle for 15.0 s");
  EXPECT_EQ(sim.logic->status().grasp_failures, 1);
  EXPECT_FALSE(sim.objects[0].attached);
}

// ---- Region takeover -----------------------------------------------------------------------------

// mav2 (team index 1, the region east of ours) broadcasts its progress, then falls silent: after
// its own sweep this agent flies every waypoint of mav2's remainder (from the leg it was on),
// keeps its descents clear of where mav2 came down, and only then lands.
TEST(MissionLogic, TakesOverTheRemainderOfASilentTeamMember) {
  planning::Region east;
  east.cells.push_back({{20, 0}, {40, 0}, {40, 20}, {20, 20}});
  east.area_m2 = 400;
  planning::SweepOptions so;
  so.altitude_m = 10.0;
  const planning::SweepPlan theirs = planning::PlanSweep(east, {0, 0}, so);
  ASSERT_GE(theirs.waypoints.size(), 4u);
  Sim sim;
  std::string error;
  ASSERT_TRUE(sim.logic->SetTeam({SmallPlan(), theirs}, 0, &error)) << error;
  PeerState peer;
  peer.agent_id = "mav2";
  peer.team_index = 1;
  peer.sweep_next_index = 3;
  peer.sweep_waypoints = static_cast<uint32_t>(theirs.waypoints.size());
  peer.p_WB = Eigen::Vector3d(30, 10, 10);
  sim.Step(Command::kStart);
  std::vector<bool> visited(theirs.waypoints.size(), false);
  bool noted = false;
  for (int i = 0; i < static_cast<int>(600 / kTickS) && sim.mode() != Mode::kLanded; ++i) {
    if (sim.t < 20'000'000'000) peer.stamp_ns = sim.t;  // then silent
    sim.peers = {peer};
    sim.Step();
    for (size_t k = 0; k < theirs.waypoints.size(); ++k) {
      visited[k] = visited[k] || (sim.p - theirs.waypoints[k].p_W).norm() < 1.0;
    }
    noted = noted || sim.Last().reason == "team: mav2 lost; taking over mav2's waypoints 2-" +
                                              std::to_string(theirs.waypoints.size() - 1);
  }
  EXPECT_TRUE(noted) << sim.Last().reason;
  EXPECT_EQ(sim.mode(), Mode::kLanded);
  for (size_t k = 2; k < theirs.waypoints.size(); ++k) EXPECT_TRUE(visited[k]) << k;
  ASSERT_EQ(sim.logic->takeover_pieces().size(), 1u);
  EXPECT_LT(sim.logic->DescentClearance(Eigen::Vector3d(30.5, 10, 0.1)), 1.1);
  EXPECT_GT(sim.logic->DescentClearance(Eigen::Vector3d(10, 10, 0.1)), 5.0);
}

// mav2 falls silent while it had claimed (not yet picked) a green disc out of every lane this
// agent flies: the disc is inherited and revisited after the sweep, seen and delivered. Negative
// control: without the claim, nobody goes there.
// A live member's sweep, longer than ours (three times the area, east of ours).
planning::SweepPlan LongEastPlan() {
  planning::Region east;
  east.cells.push_back({{25, 0}, {85, 0}, {85, 20}, {25, 20}});
  east.area_m2 = 1200;
  planning::SweepOptions so;
  so.altitude_m = 10.0;
  return planning::PlanSweep(east, {0, 0}, so);
}

PeerState LiveMember(const planning::SweepPlan& plan, uint32_t next) {
  PeerState peer;
  peer.agent_id = "mav2";
  peer.team_index = 1;
  peer.sweep_next_index = next;
  peer.sweep_waypoints = static_cast<uint32_t>(plan.waypoints.size());
  peer.sweep_end = peer.sweep_waypoints;
  peer.p_WB = plan.waypoints[next].p_W;
  return peer;
}

// Done with its own region, the agent offers to sweep the tail of a live member's longer sweep,
// flies it, announces its progress, waits until the member counts the tail as flown, then lands.
// The control: with help disabled it lands once its own region is done.
TEST(MissionLogic, HelpsALiveMemberWithTheTailOfItsSweepThenLands) {
  const planning::SweepPlan theirs = LongEastPlan();
  const size_t n = theirs.waypoints.size();
  ASSERT_GE(n, 6u);  // three legs
  double landed_without_help_s = 0.0;
  for (const bool help : {false, true}) {
    MissionOptions o = Defaults();
    o.takeover.help_enabled = help;
    Sim sim(o);
    std::string error;
    ASSERT_TRUE(sim.logic->SetTeam({SmallPlan(), theirs}, 0, &error)) << error;
    PeerState peer = LiveMember(theirs, 0);
    sim.Step(Command::kStart);
    std::vector<bool> visited(n, false);
    size_t begin = n;
    double landed_s = 0.0;
    for (int i = 0; i < static_cast<int>(900 / kTickS) && sim.mode() != Mode::kLanded; ++i) {
      peer.stamp_ns = sim.t;
      sim.peers = {peer};
      sim.Step();
      const MissionStatus& st = sim.out.status;
      if (st.help_region == 1) {
        begin = st.help_begin;
        // The member stops its own sweep at the offer's begin; it counts the tail as flown once
        // the helper says it is done.
        peer.sweep_next_index = static_cast<uint32_t>(
            st.help_next >= n ? n : std::min<size_t>(peer.sweep_next_index, begin));
        for (size_t k = begin; k < n; ++k) {
          visited[k] = visited[k] || (sim.p - theirs.waypoints[k].p_W).norm() < 1.0;
        }
      }
      landed_s = static_cast<double>(sim.t) * 1e-9;
    }
    EXPECT_EQ(sim.mode(), Mode::kLanded) << help;
    if (!help) {
      EXPECT_EQ(begin, n);  // never offered
      landed_without_help_s = landed_s;
      continue;
    }
    ASSERT_LT(begin, n);
    EXPECT_GT(begin, 0u);
    for (size_t k = begin; k < n; ++k) EXPECT_TRUE(visited[k]) << k;
    bool offered = false, done = false;
    for (const auto& tr : sim.logic->status().recent_transitions) {
      offered |= tr.reason.rfind("helping mav2: its waypoints " + std::to_string(begin) + "-" +
                                     std::to_string(n - 1),
                                 0) == 0;
      done |= tr.reason == "swept mav2's waypoints " + std::to_string(begin) + "-" +
                               std::to_string(n - 1);
    }
    EXPECT_TRUE(offered);
    EXPECT_TRUE(done);
    EXPECT_EQ(sim.out.status.help_region, -1);  // cleared once the member counted it
    EXPECT_GT(landed_s, landed_without_help_s + 20.0);  // it flew the piece before landing
  }
}

// The helped side: a peer offers to sweep our tail from leg start k. We stop there and wait;
// when the helper reports the piece done, the tail counts as flown (reported as a finished sweep,
// so that nobody takes it over) and we land. If the helper is lost before it is done, the tail is
// ours again and we sweep it ourselves.
TEST(MissionLogic, StopsItsSweepForAHelperAndSweepsTheTailItselfIfTheHelperIsLost) {
  const planning::SweepPlan ours = SmallPlan();
  const size_t n = ours.waypoints.size();
  size_t k = n;
  for (size_t i = n; i-- > 1;) {
    if (ours.waypoints[i].kind == planning::WaypointKind::kLegStart) {
      k = i;
      break;
    }
  }
  ASSERT_LT(k, n);
  ASSERT_EQ(ours.waypoints[n - 1].kind, planning::WaypointKind::kLegEnd);
  // The offer from the last leg's start, and from the middle of the last leg.
  for (const auto& [begin, fraction] : {std::pair<size_t, double>{k, 0.0}, {n - 1, 0.5}}) {
    for (const bool helper_finishes : {true, false}) {
      SCOPED_TRACE("begin " + std::to_string(begin) + " fraction " + std::to_string(fraction) +
                   (helper_finishes ? ", the helper finishes" : ", the helper is lost"));
      Sim sim;
      std::string error;
      ASSERT_TRUE(sim.logic->SetTeam({ours, LongEastPlan()}, 0, &error)) << error;
      PeerState helper;
      helper.agent_id = "mav2";
      helper.team_index = 1;
      helper.sweep_waypoints = static_cast<uint32_t>(LongEastPlan().waypoints.size());
      helper.sweep_next_index = helper.sweep_end = helper.sweep_waypoints;  // its own sweep done
      helper.p_WB = Eigen::Vector3d(30, 10, 10);
      helper.help_region = 0;
      helper.help_begin = helper.help_next = static_cast<uint32_t>(begin);
      helper.help_begin_fraction = fraction;
      sim.Step(Command::kStart);
      bool visited_tail = false;
      double waited_since_s = -1.0;
      Eigen::Vector3d waited_at = Eigen::Vector3d::Zero();
      const std::string wait_note = "sweep done up to waypoint " + std::to_string(begin) +
                                    ": waiting for mav2 to sweep the rest";
      for (int i = 0; i < static_cast<int>(600 / kTickS) && sim.mode() != Mode::kLanded; ++i) {
        const double t_s = static_cast<double>(sim.t) * 1e-9;
        if (helper_finishes || waited_since_s < 0 || t_s < waited_since_s + 10.0) {
          helper.stamp_ns = sim.t;  // heard; in the second run silent 10 s into our wait
        }
        if (helper_finishes && waited_since_s >= 0 && t_s > waited_since_s + 10.0) {
          helper.help_next = static_cast<uint32_t>(n);  // its piece is done
        }
        sim.peers = {helper};
        sim.Step();
        if (waited_since_s < 0 && sim.Last().reason == wait_note) {
          waited_since_s = t_s;
          waited_at = sim.p;
        }
        visited_tail |= (sim.p - ours.waypoints[n - 1].p_W).norm() < 1.0;
      }
      ASSERT_GE(waited_since_s, 0.0);
      // It stops where the helper starts (inside the leg), or at the end of the leg before.
      const Eigen::Vector3d stop =
          fraction > 0.0 ? CutPoint(ours, begin, fraction) : ours.waypoints[begin - 1].p_W;
      EXPECT_LT((waited_at - stop).head<2>().norm(), 1.0);
      EXPECT_EQ(sim.mode(), Mode::kLanded);
      EXPECT_EQ(visited_tail, !helper_finishes);
      EXPECT_EQ(sim.out.status.sweep_next_index, n);
      EXPECT_EQ(sim.out.status.sweep_end, helper_finishes ? begin : n);
    }
  }
}

TEST(MissionLogic, ALostMembersClaimedObjectIsRevisitedAndDelivered) {
  planning::Region east;
  east.cells.push_back({{20, 0}, {40, 0}, {40, 20}, {20, 20}});
  east.area_m2 = 400;
  planning::SweepOptions so;
  so.altitude_m = 10.0;
  const planning::SweepPlan theirs = planning::PlanSweep(east, {0, 0}, so);
  for (bool claimed : {true, false}) {
    Sim sim;
    std::string error;
    ASSERT_TRUE(sim.logic->SetTeam({SmallPlan(), theirs}, 0, &error)) << error;
    FakeObject disc{Eigen::Vector3d(52, 30, 0.1)};
    disc.color = "green";
    sim.objects = {disc};
    PeerState peer;
    peer.agent_id = "mav2";
    peer.team_index = 1;
    peer.sweep_next_index = static_cast<uint32_t>(theirs.waypoints.size());  // its sweep was done
    peer.sweep_waypoints = static_cast<uint32_t>(theirs.waypoints.size());
    peer.p_WB = Eigen::Vector3d(42, 22, 10);  // on its way: it comes down away from the disc
    peer.claim.active = claimed;
    peer.claim.p_WO = disc.p;
    peer.claim.color = "green";
    peer.claim.priority = 13.0;  // claimed from where it is (12.8 m): a claim ClaimJudge believes
    sim.Step(Command::kStart);
    bool noted = false;
    for (int i = 0; i < static_cast<int>(900 / kTickS) && sim.mode() != Mode::kLanded; ++i) {
      if (sim.t < 20'000'000'000) peer.stamp_ns = sim.t;  // then silent
      sim.peers = {peer};
      sim.Step();
      noted = noted || sim.Last().reason.find("mav2's green object at (52.0, 30.0) to revisit") !=
                           std::string::npos;
    }
    EXPECT_EQ(sim.mode(), Mode::kLanded) << claimed;
    EXPECT_EQ(noted, claimed) << sim.Last().reason;
    EXPECT_EQ(sim.objects[0].delivered, claimed) << "claimed: " << claimed;
    if (sim.objects[0].delivered != claimed) {
      for (const auto& tr : sim.logic->status().recent_transitions) {
        std::fprintf(stderr, "  %s\n", tr.reason.c_str());
      }
    }
  }
}

// ---- A whole (small) mission ---------------------------------------------------------------------

TEST(MissionLogic, DeliversEveryObjectInTheRegionThenLands) {
  Sim sim;
  sim.objects = {FakeObject{Eigen::Vector3d(4, 8, 0.1)}, FakeObject{Eigen::Vector3d(15, 3, 0.1)},
                 FakeObject{Eigen::Vector3d(12, 17, 0.1)}};
  sim.objects[1].color = "green";
  sim.objects[2].color = "blue";
  FakeObject moving{Eigen::Vector3d(2, 16, 0.1)};
  moving.v = Eigen::Vector3d(1.0 / 3.6, 0, 0);  // 1 km/h
  moving.color = "yellow";
  sim.objects.push_back(moving);
  sim.arena_min = 0.0;
  sim.arena_max = 20.0;
  sim.Step(Command::kStart);
  ASSERT_TRUE(sim.RunUntil(Mode::kLanded, 900));
  EXPECT_EQ(sim.logic->status().objects_delivered, 4);
  for (const auto& o : sim.objects) EXPECT_TRUE(o.delivered) << o.color;
  EXPECT_EQ(sim.logic->status().grasp_failures, 0);
  // The last transitions: region done, landed.
  const auto& log = sim.logic->status().recent_transitions;
  ASSERT_GE(log.size(), 2u);
  EXPECT_EQ(log[log.size() - 2].reason, "region done, no known objects");
  EXPECT_EQ(log.back().reason, "touchdown");
}

// ---- Obstacles ----------------------------------------------------------------------------------

// Landing never comes down onto an obstacle (here a box as the wreck of a lost member would be):
// the vehicle moves at its height to the nearest clear spot, then descends. (Seen in a killed-
// agent run: the survivor revisited the lost member's object, found nothing, landed where it was
// and came down on the wreck.)
TEST(MissionLogic, LandsBesideAnObstacleNotOntoIt) {
  Sim sim;
  common::Aabb wreck;
  wreck.lo_W << 9.0, 9.0, 0.0;
  wreck.hi_W << 11.0, 11.0, 1.0;
  sim.logic->SetStaticObstacles({wreck});
  const Eigen::Vector3d spot = sim.logic->LandingSpot(Eigen::Vector3d(10.2, 10.1, 10.0));
  const double need = Defaults().pick_clearance_m;
  EXPECT_GE(sim.logic->DescentClearance(Eigen::Vector3d(spot.x(), spot.y(), 0.0)), need);
  EXPECT_LT((spot.head<2>() - Eigen::Vector2d(10.2, 10.1)).norm(), 1.0 + need + 0.6) << "the nearest";
  EXPECT_EQ(spot.z(), 10.0);
  const Eigen::Vector3d open = sim.logic->LandingSpot(Eigen::Vector3d(2, 2, 10));
  EXPECT_EQ(open, Eigen::Vector3d(2, 2, 10));
  // In flight: over the wreck when told to land, it lands beside it.
  sim.Step(Command::kStart);
  ASSERT_TRUE(sim.RunUntil(Mode::kExplore, 60));
  sim.p = Eigen::Vector3d(10.2, 10.1, sim.p.z());
  sim.Step(Command::kLand);
  ASSERT_TRUE(sim.RunUntil(Mode::kLanded, 120));
  EXPECT_GE(sim.logic->DescentClearance(Eigen::Vector3d(sim.p.x(), sim.p.y(), 0.0)), need - 0.2);
}

TEST(MissionLogic, DeliveryTransitKeepsClearanceFromPole) {
  // A 12 m pole right on the straight line from the pick-up (4, 8) to the drop box (10, -5).
  const Eigen::Vector2d pole(7.0, 1.5);
  octomap::OcTree tree(0.1);
  for (double z = 0.05; z < 12.0; z += 0.1) {
    for (double x = -0.3; x <= 0.3; x += 0.05) {
      for (double y = -0.3; y <= 0.3; y += 0.05) {
        if (x * x + y * y <= 0.09) {
          tree.updateNode(octomap::point3d(static_cast<float>(pole.x() + x),
                                           static_cast<float>(pole.y() + y),
                                           static_cast<float>(z)),
                          true);
        }
      }
    }
  }
  planning::ObstacleMapOptions mo;
  mo.clearance_m = 1.5;
  mo.voxel_size_m = 0.25;
  mo.min_W = Eigen::Vector3d(-5, -10, 0.5);
  mo.max_W = Eigen::Vector3d(25, 25, 14);
  const planning::ObstacleMap map(tree, mo);
  ASSERT_TRUE(map.error().empty());
  ASSERT_FALSE(map.SegmentFree({4, 8, 10}, {10, -5, 10}));
  Sim sim(Defaults(), SmallPlan(), &map);
  sim.Reach(Mode::kDeliver);
  double closest = 1e9;
  while (sim.mode() == Mode::kDeliver) {
    sim.Step();
    closest = std::min(closest, (sim.p.head<2>() - pole).norm() - 0.3);
  }
  EXPECT_EQ(sim.mode(), Mode::kRelease);
  // The vehicle lags the carrot a little on corners: allow 0.3 m of the 1.5 m clearance.
  EXPECT_GE(closest, 1.2);
}

// ---- Wire mapping helpers ------------------------------------------------------------------------

TEST(MissionLogic, GripperActionsPerTick) {
  Sim sim;
  sim.Reach(Mode::kGrasp);
  EXPECT_EQ(sim.out.gripper.action, GripperAction::kMagnetize);  // on the tick the ball is reached
  int remagnetize = 0, none = 0;
  while (sim.mode() == Mode::kGrasp) {
    sim.Step();
    if (sim.mode() != Mode::kGrasp) break;
    remagnetize += sim.out.gripper.action == GripperAction::kRemagnetize;
    none += sim.out.gripper.action == GripperAction::kNone;
  }
  EXPECT_GT(remagnetize, 0);
  EXPECT_GT(none, 10 * remagnetize);  // a pulse only every remagnetize_period_s
  ASSERT_TRUE(sim.RunUntil(Mode::kRelease, 120));
  EXPECT_EQ(sim.out.gripper.action, GripperAction::kDemagnetize);
  sim.Step();
  EXPECT_EQ(sim.out.gripper.action, GripperAction::kNone);
}

TEST(MissionLogic, ContactFlagFromGripperComponentIsEnough) {
  Sim sim;
  sim.Reach(Mode::kGrasp);
  sim.forced_contacts = 0;
  sim.in.gripper.contact = true;  // the component's own inference, no per-sensor count
  sim.Step();
  EXPECT_EQ(sim.mode(), Mode::kVerifyGrasp);
}

TEST(MissionLogic, CoastingTrackCountsAsLost) {
  Sim sim;
  sim.Reach(Mode::kServo);
  // The tracker keeps publishing the track, but without detections for 4 s (> 3 s).
  sim.visible = false;
  for (int i = 0; i < 3 && sim.mode() == Mode::kServo; ++i) {
    TrackedObject coasting;
    coasting.track_id = 1;
    coasting.color = "red";
    coasting.p_WO = sim.objects[0].p;
    coasting.stamp_ns = sim.t;
    coasting.time_since_update_s = 4.0;
    sim.in.tracks = {coasting};
    sim.t += kTickNs;
    sim.in.stamp_ns = sim.in.vehicle.stamp_ns = sim.t;
    sim.out = sim.logic->Tick(sim.in);
  }
  EXPECT_EQ(sim.mode(), Mode::kExplore);
  EXPECT_EQ(sim.Last().reason, "object lost while servoing");
}

TEST(MissionLogic, AgentStateModeCodes) {
  EXPECT_EQ(AgentStateModeCode(Mode::kIdle), 0);
  EXPECT_EQ(AgentStateModeCode(Mode::kTakeOff), 1);
  EXPECT_EQ(AgentStateModeCode(Mode::kExplore), 2);
  EXPECT_EQ(AgentStateModeCode(Mode::kServo), 3);
  EXPECT_EQ(AgentStateModeCode(Mode::kRecover), 3);
  EXPECT_EQ(AgentStateModeCode(Mode::kGrasp), 4);
  EXPECT_EQ(AgentStateModeCode(Mode::kVerifyGrasp), 4);
  EXPECT_EQ(AgentStateModeCode(Mode::kDeliver), 5);
  EXPECT_EQ(AgentStateModeCode(Mode::kRelease), 6);
  EXPECT_EQ(AgentStateModeCode(Mode::kLand), 7);
  EXPECT_EQ(AgentStateModeCode(Mode::kLanded), 8);
  EXPECT_STREQ(ModeName(Mode::kVerifyGrasp), "verify_grasp");
}

TEST(MissionLogic, SweepProgressReported) {
  Sim sim;
  sim.Step(Command::kStart);
  EXPECT_DOUBLE_EQ(sim.out.status.sweep_progress, 0.0);
  ASSERT_TRUE(sim.RunUntil(Mode::kLand, 200));
  EXPECT_DOUBLE_EQ(sim.out.status.sweep_progress, 1.0);
}

// ---- Status, inputs, options --------------------------------------------------------------------

TEST(MissionLogic, TransitionsAreLoggedAndBounded) {
  MissionOptions o = Defaults();
  o.transition_log_size = 4;
  Sim sim(o);
  sim.Reach(Mode::kRelease);
  const MissionStatus& s = sim.logic->status();
  EXPECT_EQ(s.recent_transitions.size(), 4u);
  EXPECT_EQ(s.transitions_total, 7);  // idle>takeoff>explore>servo>grasp>verify>deliver>release
  for (size_t i = 1; i < s.recent_transitions.size(); ++i) {
    EXPECT_EQ(s.recent_transitions[i].from, s.recent_transitions[i - 1].to);
    EXPECT_GE(s.recent_transitions[i].stamp_ns, s.recent_transitions[i - 1].stamp_ns);
    EXPECT_FALSE(s.recent_transitions[i].reason.empty());
  }
  EXPECT_EQ(s.recent_transitions.back().to, Mode::kRelease);
  EXPECT_EQ(sim.out.status.mode, Mode::kRelease);
}

TEST(MissionLogic, ObjectsInTheDropBoxAreIgnored) {
  Sim sim;
  sim.objects.push_back(FakeObject{Eigen::Vector3d(10.5, -4.5, 0.1)});  // in the box
  sim.Step(Command::kStart);
  ASSERT_TRUE(sim.RunUntil(Mode::kExplore, 30));
  sim.p = Eigen::Vector3d(10, -4, 10);  // right above the box
  sim.Run(1.0);
  EXPECT_EQ(sim.mode(), Mode::kExplore);
  EXPECT_EQ(sim.logic->memory().objects().size(), 0u);
}

TEST(MissionLogic, BadInputsAreRejectedAndCounted) {
  Sim sim;
  sim.Step(Command::kStart);
  sim.Run(1.0);
  sim.in.vehicle.p_WB.x() = std::nan("");
  sim.odometry = false;
  sim.in.vehicle.stamp_ns = sim.t + kTickNs;
  sim.Step();
  EXPECT_GE(sim.logic->status().rejected_inputs, 1);
  EXPECT_EQ(sim.mode(), Mode::kTakeOff);  // the last good state is still fresh
  // Time going backwards: the tick is rejected and the last output repeated.
  MissionInputs back = sim.in;
  back.stamp_ns = sim.t - 10 * kTickNs;
  const MissionOutput repeated = sim.logic->Tick(back);
  EXPECT_EQ(repeated.mode, Mode::kTakeOff);
  EXPECT_GE(sim.logic->status().rejected_inputs, 2);
  // Out-of-range Hall count and a NaN track.
  sim.odometry = true;
  sim.forced_contacts = 9;
  TrackedObject nan_track;
  nan_track.p_WO.x() = std::nan("");
  sim.Step();
  sim.in.tracks = {nan_track};
  const int before = sim.logic->status().rejected_inputs;
  sim.logic->Tick(sim.in);
  EXPECT_GT(sim.logic->status().rejected_inputs, before);
}

TEST(MissionLogic, OptionsValidationNamesTheField) {
  MissionOptions o = Defaults();
  EXPECT_TRUE(o.IsValid()) << o.Validate();
  o.battery_critical_v = 30.0;
  EXPECT_NE(o.Validate().find("battery_critical_v"), std::string::npos);
  o = Defaults();
  o.timeouts.grasp_s = 0.0;
  EXPECT_NE(o.Validate().find("timeouts.grasp_s"), std::string::npos);
  o = Defaults();
  o.servo.descent_speed_mps = 10.0;
  EXPECT_NE(o.Validate().find("servo.descent_speed_mps"), std::string::npos);
  o = Defaults();
  o.release_inset_m = 1.5;  // half the 3 m box: nowhere to release
  EXPECT_NE(o.Validate().find("release_inset_m"), std::string::npos);
  o = Defaults();
  o.release_max_speed_mps = 0.0;
  EXPECT_NE(o.Validate().find("release_max_speed_mps"), std::string::npos);
  o = Defaults();
  o.memory.max_failures = 0;
  EXPECT_NE(o.Validate().find("memory.max_failures"), std::string::npos);
  std::string error;
  EXPECT_EQ(MissionLogic::Create(o, SmallPlan(), nullptr, &error), nullptr);
  EXPECT_NE(error.find("max_failures"), std::string::npos);
  EXPECT_EQ(MissionLogic::Create(Defaults(), planning::SweepPlan(), nullptr, &error), nullptr);
  EXPECT_NE(error.find("sweep plan"), std::string::npos);
}

TEST(MissionLogic, DeterministicForTheSameInputs) {
  std::vector<Eigen::Vector3d> ref_a, ref_b;
  for (auto* refs : {&ref_a, &ref_b}) {
    Sim sim;
    sim.Reach(Mode::kRelease);
    for (int i = 0; i < 20; ++i) refs->push_back(sim.Step().reference.p_W);
  }
  ASSERT_EQ(ref_a.size(), ref_b.size());
  for (size_t i = 0; i < ref_a.size(); ++i) EXPECT_EQ(ref_a[i], ref_b[i]);
}

// ---- Operator commands (MissionCommand) ---------------------------------------------------------

uint32_t g_sequence = 0;

// One tick with an operator's command.
const MissionOutput& Operate(Sim& sim, Command c) {
  sim.in.operator_commands = {OperatorCommand{c, "operator", ++g_sequence}};
  sim.Step();
  sim.in.operator_commands.clear();
  return sim.out;
}

TEST(MissionCommands, PauseOnTheGroundAndResumeUnpausedAreReportedNoOps) {
  Sim sim;
  Operate(sim, Command::kPause);
  EXPECT_EQ(sim.mode(), Mode::kIdle);
  EXPECT_EQ(sim.logic->status().last_command.command, Command::kPause);
  EXPECT_EQ(sim.logic->status().last_command.issuer, "operator");
  EXPECT_EQ(sim.logic->status().last_command.sequence, g_sequence);
  EXPECT_EQ(sim.logic->status().last_command_result, "ignored: on the ground");
  EXPECT_TRUE(sim.out.transitioned);  // published, so the operator sees the answer
  EXPECT_NE(sim.Last().reason.find("operator #"), std::string::npos) << sim.Last().reason;
  Operate(sim, Command::kStart);
  EXPECT_EQ(sim.mode(), Mode::kTakeOff);
  EXPECT_EQ(sim.logic->status().last_command_result, "accepted: idle -> take_off");
  Operate(sim, Command::kResume);
  EXPECT_EQ(sim.mode(), Mode::kTakeOff);
  EXPECT_EQ(sim.logic->status().last_command_result, "ignored: not paused");
  EXPECT_EQ(sim.logic->status().operator_commands, 3);
  EXPECT_EQ(sim.logic->status().ignored_commands, 2);
}

// The transition a command caused on the last tick (the same tick may step the state on).
const Transition& CommandTransition(const Sim& sim) {
  const auto& log = sim.logic->status().recent_transitions;
  for (auto it = log.rbegin(); it != log.rend(); ++it) {
    if (it->reason.find("operator #") != std::string::npos) return *it;
  }
  return log.back();
}

TEST(MissionCommands, PauseHoversAndResumeContinuesTheSweep) {
  Sim sim;
  sim.Reach(Mode::kExplore);
  sim.visible = false;  // nothing to pick up: only the sweep
  sim.Run(5.0);
  const size_t before = sim.logic->progress().next_index;
  Operate(sim, Command::kPause);
  ASSERT_EQ(sim.mode(), Mode::kPaused);
  EXPECT_EQ(AgentStateModeCode(Mode::kPaused), 10);
  const Eigen::Vector3d at_pause = sim.p;
  sim.Run(60.0);  // longer than any state's timeout but explore's
  EXPECT_EQ(sim.mode(), Mode::kPaused);
  EXPECT_LT((sim.p - at_pause).norm(), 2.0);  // braked from cruise speed and held there
  EXPECT_LT(sim.v.norm(), 0.05);
  EXPECT_EQ(sim.logic->progress().next_index, before);
  Operate(sim, Command::kResume);
  EXPECT_EQ(sim.mode(), Mode::kExplore);
  EXPECT_EQ(sim.Last().from, Mode::kPaused);
  sim.Run(30.0);
  EXPECT_GT(sim.logic->progress().next_index, before);
}

// Every flying state: paused, held longer than its timeout, resumed into the same state, and
// the mission still delivers the object.
TEST(MissionCommands, EveryFlyingStateResumesWhereItWasAndStillDelivers) {
  for (Mode m : {Mode::kTakeOff, Mode::kExplore, Mode::kServo, Mode::kGrasp, Mode::kVerifyGrasp,
                 Mode::kDeliver, Mode::kRelease}) {
    SCOPED_TRACE(ModeName(m));
    Sim sim;
    sim.Reach(m);
    Operate(sim, Command::kPause);
    ASSERT_EQ(sim.mode(), Mode::kPaused);
    const MagnetCommand magnet = sim.out.gripper.magnet;
    sim.Run(45.0);  // > servo_s, grasp_s, verify_s, release_s, takeoff_s
    EXPECT_EQ(sim.mode(), Mode::kPaused);
    EXPECT_EQ(sim.out.gripper.magnet, magnet);  // an object in hand stays in hand
    Operate(sim, Command::kResume);
    EXPECT_EQ(CommandTransition(sim).from, Mode::kPaused);
    EXPECT_EQ(CommandTransition(sim).to, m);
    for (int i = 0; i < static_cast<int>(240 / kTickS) &&
                    sim.logic->status().objects_delivered == 0; ++i) {
      sim.Step();
    }
    EXPECT_EQ(sim.logic->status().objects_delivered, 1);
  }
}

TEST(MissionCommands, ReturnAndLandFliesHomeAndLandsThere) {
  Sim sim;
  sim.p = Eigen::Vector3d(2, 3, 0);  // home
  sim.Reach(Mode::kExplore);
  sim.visible = false;
  sim.Run(8.0);
  ASSERT_EQ(sim.mode(), Mode::kExplore);
  ASSERT_GT((sim.p.head<2>() - Eigen::Vector2d(2, 3)).norm(), 3.0);
  Operate(sim, Command::kReturnAndLand);
  ASSERT_EQ(sim.mode(), Mode::kReturn) << sim.Last().reason;
  EXPECT_EQ(AgentStateModeCode(Mode::kReturn), 11);
  EXPECT_FALSE(sim.out.claim.active);
  Operate(sim, Command::kReturnAndLand);
  EXPECT_EQ(sim.logic->status().last_command_result, "ignored: already returning");
  ASSERT_TRUE(sim.RunUntil(Mode::kLand, 60));
  EXPECT_EQ(sim.Last().reason, "home reached");
  ASSERT_TRUE(sim.RunUntil(Mode::kLanded, 60));
  EXPECT_LT((sim.p.head<2>() - Eigen::Vector2d(2, 3)).norm(), 1.0);
}

TEST(MissionCommands, ReturnWhileCarryingDeliversFirst) {
  Sim sim;
  sim.Reach(Mode::kDeliver);
  Operate(sim, Command::kReturnAndLand);
  EXPECT_EQ(sim.mode(), Mode::kDeliver);
  EXPECT_TRUE(sim.out.status.return_pending);
  EXPECT_EQ(sim.logic->status().last_command_result,
            "accepted: return after the delivery in hand");
  ASSERT_TRUE(sim.RunUntil(Mode::kReturn, 60));
  EXPECT_EQ(sim.logic->status().objects_delivered, 1);
  EXPECT_FALSE(sim.out.status.return_pending);
  ASSERT_TRUE(sim.RunUntil(Mode::kLanded, 120));
  EXPECT_LT(sim.p.head<2>().norm(), 1.0);  // home: the origin
}

TEST(MissionCommands, ReturnWhileGraspingAbortsTheGraspAndReleasesTheMagnet) {
  Sim sim;
  sim.Reach(Mode::kGrasp);
  ASSERT_EQ(sim.out.gripper.magnet, MagnetCommand::kOn);
  Operate(sim, Command::kReturnAndLand);
  EXPECT_EQ(sim.mode(), Mode::kReturn);
  EXPECT_EQ(sim.out.gripper.magnet, MagnetCommand::kOff);
}

TEST(MissionCommands, LandAndReturnWhilePaused) {
  {
    Sim sim;
    sim.Reach(Mode::kExplore);
    Operate(sim, Command::kPause);
    Operate(sim, Command::kLand);
    EXPECT_EQ(sim.mode(), Mode::kLand);
    EXPECT_EQ(sim.logic->status().last_command_result, "accepted: paused -> land");
    ASSERT_TRUE(sim.RunUntil(Mode::kLanded, 60));
  }
  {
    Sim sim;
    sim.Reach(Mode::kDeliver);
    Operate(sim, Command::kPause);
    Operate(sim, Command::kReturnAndLand);  // resumes the delivery, then returns
    EXPECT_EQ(sim.mode(), Mode::kDeliver);
    EXPECT_TRUE(sim.out.status.return_pending);
    ASSERT_TRUE(sim.RunUntil(Mode::kLanded, 180));
    EXPECT_EQ(sim.logic->status().objects_delivered, 1);
  }
}

TEST(MissionCommands, SafetyExitsStillApplyWhilePaused) {
  {
    Sim sim;
    sim.Reach(Mode::kExplore);
    Operate(sim, Command::kPause);
    sim.battery_v = 19.0;  // critical
    sim.Step();
    EXPECT_EQ(sim.mode(), Mode::kLand);
  }
  {
    Sim sim;
    sim.Reach(Mode::kDeliver);
    Operate(sim, Command::kPause);
    sim.battery_v = 20.5;  // low: a paused delivery still counts as delivering
    sim.Step();
    EXPECT_EQ(sim.mode(), Mode::kPaused);
  }
  {
    Sim sim;
    sim.Reach(Mode::kExplore);
    Operate(sim, Command::kPause);
    sim.odometry = false;
    sim.Run(1.0);
    EXPECT_EQ(sim.mode(), Mode::kLand);
    EXPECT_EQ(sim.Last().reason, "odometry stale");
  }
}

TEST(MissionCommands, LandCommandLandsFromEveryFlyingStateWithinATick) {
  for (Mode m : {Mode::kTakeOff, Mode::kExplore, Mode::kServo, Mode::kGrasp, Mode::kVerifyGrasp,
                 Mode::kDeliver, Mode::kRelease}) {
    SCOPED_TRACE(ModeName(m));
    Sim sim;
    sim.Reach(m);
    Operate(sim, Command::kLand);
    EXPECT_EQ(sim.mode(), Mode::kLand);
    ASSERT_TRUE(sim.RunUntil(Mode::kLanded, 90));
  }
}

TEST(CommandFilter, ActsOnceOnEachCommandForThisAgent) {
  CommandFilter f("mav2");
  OperatorCommand c;
  std::string why;
  CommandSample s{"operator", 1, 2, "", 100};
  EXPECT_TRUE(f.Accept(s, &c, &why));
  EXPECT_EQ(c.command, Command::kPause);
  EXPECT_EQ(c.issuer, "operator");
  EXPECT_EQ(c.sequence, 1u);
  EXPECT_FALSE(f.Accept(s, &c, &why));  // a repair / history replay
  EXPECT_TRUE(why.empty());
  s.target = "mav1";
  s.sequence = 2;
  EXPECT_FALSE(f.Accept(s, &c, &why));  // for another agent
  s.target = "mav2";
  s.code = 5;
  EXPECT_TRUE(f.Accept(s, &c, &why));
  EXPECT_EQ(c.command, Command::kLand);
  // A restarted issuer counting from 1 again: a new stamp makes it a new command.
  EXPECT_TRUE(f.Accept(CommandSample{"operator", 1, 3, "", 900}, &c, &why));
  EXPECT_EQ(f.stats().accepted, 3u);
  EXPECT_EQ(f.stats().duplicates, 1u);
  EXPECT_EQ(f.stats().other_target, 1u);
}

TEST(CommandFilter, RejectsInvalidCommandsWithAReason) {
  CommandFilter f("mav1");
  OperatorCommand c;
  std::string why;
  EXPECT_FALSE(f.Accept(CommandSample{"", 1, 1, "", 0}, &c, &why));
  EXPECT_NE(why.find("issuer"), std::string::npos);
  for (uint8_t code : {0, 6, 255}) {
    EXPECT_FALSE(f.Accept(CommandSample{"op", 1, code, "", 0}, &c, &why));
    EXPECT_NE(why.find("expected 1 (start) .. 5 (land)"), std::string::npos) << why;
  }
  EXPECT_EQ(f.stats().rejected, 4u);
  EXPECT_EQ(f.stats().accepted, 0u);
}

}  // namespace
}  // namespace magpie::mission
