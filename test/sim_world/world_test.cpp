#include "magpie/sim/world.hpp"

#include "magpie/sim/hover_controller.hpp"
#include "magpie/sim/report.hpp"

#include <cstdio>
#include <functional>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

namespace magpie::sim {
namespace {

const std::string kDir = std::string(MAGPIE_SOURCE_DIR) + "/bringup/scenarios/";

Scenario LoadOrDie(const std::string& yaml) {
  const auto r = LoadScenarioString(yaml, "world_test.yaml");
  EXPECT_TRUE(r.ok()) << r.ErrorText();
  return r.ok() ? *r.scenario : Scenario();
}

// One MAV hovering with its magnet face exactly on a disc's top at (10, 10).
std::string GripScenario(double paint_failure, const std::string& drop_center = "[10, 10]",
                         const std::string& objects =
                             "[{kind: static, color: red, diameter_m: 0.2, position: [10, 10]}]",
                         const std::string& start = "[10, 10, 0.33]") {
  return "name: grip\nseed: 5\narena: {boundary: [[0, 0], [20, 0], [20, 20], [0, 20]]}\n"
         "drop_zone: {center: " +
         drop_center +
         ", size: [2, 2]}\n"
         "agents: [{id: mav1, start: " +
         start +
         "}]\n"
         "objects: " +
         objects +
         "\n"
         "moving_objects: {turn_rate_std_radps: 0.0}\n"
         "gripper: {paint_failure_probability: " +
         std::to_string(paint_failure) + "}\n";
}

AttitudeThrustInput Hover(const World& w, int agent, double extra_mass = 0.0) {
  AttitudeThrustInput u;
  u.thrust_n = (w.vehicle(agent).params().mass_kg + extra_mass) * kGravity;
  return u;
}

TEST(World, GripperAttachesCarriesAndDelivers) {
  World w(LoadOrDie(GripScenario(0.0)));
  w.SetAttitudeThrust(0, Hover(w, 0));
  w.Step(0.1);
  EXPECT_EQ(w.gripper(0).held_object(), -1);  // magnet off: no grip
  w.SetGripper(0, GripperCommand{true});
  w.Step(0.2);
  EXPECT_EQ(w.gripper(0).magnet(), MagnetState::kTurningOn);  // 0.3 s transition
  EXPECT_EQ(w.gripper(0).held_object(), -1);
  w.Step(0.2);
  EXPECT_EQ(w.gripper(0).magnet(), MagnetState::kOn);
  ASSERT_EQ(w.gripper(0).held_object(), 0);
  EXPECT_EQ(w.objects()[0].status, ObjectStatus::kCarried);
  // Climb with the payload: the disc rides with the magnet face.
  AttitudeThrustInput climb = Hover(w, 0, 0.1);
  climb.thrust_n += 4.0;
  w.SetAttitudeThrust(0, climb);
  w.Step(1.5);
  w.SetAttitudeThrust(0, Hover(w, 0, 0.1));
  w.Step(1.0);
  const double z = w.vehicle_state(0).p_WB.z();
  EXPECT_GT(z, 1.5);
  EXPECT_LT((w.objects()[0].p_W - w.p_WG(0)).norm(), 1e-9);
  // Release above the drop box: the disc falls into it after the off transition.
  w.SetGripper(0, GripperCommand{false});
  w.Step(0.2);
  EXPECT_EQ(w.objects()[0].status, ObjectStatus::kCarried);  // still turning off
  w.Step(0.2);
  EXPECT_NE(w.objects()[0].status, ObjectStatus::kCarried);
  w.Step(2.0);
  EXPECT_EQ(w.objects()[0].status, ObjectStatus::kDelivered);
  EXPECT_EQ(w.score().delivered(), 1);
  EXPECT_EQ(w.score().delivered_by_color.at("red"), 1);
  EXPECT_EQ(w.score().delivered_by_kind.at("static"), 1);
  EXPECT_EQ(w.score().deliveries[0].agent, 0);
  EXPECT_TRUE(w.finished());  // everything delivered
}

TEST(World, ReleaseOutsideTheDropBoxIsNotADelivery) {
  World w(LoadOrDie(GripScenario(0.0, "[2, 2]")));
  w.SetAttitudeThrust(0, Hover(w, 0));
  w.SetGripper(0, GripperCommand{true});
  w.Step(0.5);
  ASSERT_EQ(w.gripper(0).held_object(), 0);
  w.SetGripper(0, GripperCommand{false});
  w.Step(1.0);
  EXPECT_EQ(w.objects()[0].status, ObjectStatus::kOnGround);
  EXPECT_EQ(w.score().delivered(), 0);
  EXPECT_EQ(w.score().objects_dropped_outside, 1);
}

TEST(World, PaintLayerDefeatsEveryAttemptAtProbabilityOne) {
  World w(LoadOrDie(GripScenario(1.0)));
  w.SetAttitudeThrust(0, Hover(w, 0));
  for (int k = 0; k < 5; ++k) {  // re-magnetise five times
    w.SetGripper(0, GripperCommand{true});
    w.Step(0.5);
    w.SetGripper(0, GripperCommand{false});
    w.Step(0.5);
  }
  EXPECT_EQ(w.gripper(0).held_object(), -1);
  EXPECT_EQ(w.score().grasp_attempts, 5);
  EXPECT_EQ(w.score().grasp_failures, 5);
}

TEST(World, PaintFailureRateMatchesProbability) {
  int attempts = 0, failures = 0;
  for (uint64_t seed = 0; seed < 400; ++seed) {
    World w(LoadOrDie(GripScenario(0.3)), seed);
    w.SetAttitudeThrust(0, Hover(w, 0));
    w.SetGripper(0, GripperCommand{true});
    w.Step(0.35);
    attempts += w.score().grasp_attempts;
    failures += w.score().grasp_failures;
    EXPECT_EQ(w.score().grasp_attempts, 1);
    EXPECT_EQ(w.gripper(0).held_object() == -1, w.score().grasp_failures == 1);
  }
  EXPECT_EQ(attempts, 400);
  EXPECT_NEAR(failures / 400.0, 0.3, 0.07);  // 3 sigma of a binomial(400, 0.3)
}

TEST(World, NoGripWithoutContactOrWhenTooFast) {
  // Face 5 cm above the disc: no contact.
  World high(LoadOrDie(GripScenario(0.0, "[10, 10]",
                                    "[{kind: static, color: red, diameter_m: 0.2, position: "
                                    "[10, 10]}]",
                                    "[10, 10, 0.38]")));
  high.SetAttitudeThrust(0, Hover(high, 0));
  high.SetGripper(0, GripperCommand{true});
  high.Step(1.0);
  EXPECT_EQ(high.gripper(0).held_object(), -1);
  EXPECT_EQ(high.score().grasp_attempts, 0);
  // A disc passing under at 1 m/s (above max_attach_speed_mps) is not gripped; at 0.28 m/s it is.
  for (const double speed : {1.0, 0.28}) {
    World w(LoadOrDie(GripScenario(
        0.0, "[2, 2]",
        "[{kind: moving, color: yellow, diameter_m: 0.2, position: [10, 10], speed_mps: " +
            std::to_string(speed) + ", heading_rad: 0}]",
        "[11, 10, 0.33]")));
    w.SetAttitudeThrust(0, Hover(w, 0));
    w.SetGripper(0, GripperCommand{true});
    w.Step(5.0);
    EXPECT_EQ(w.gripper(0).held_object() == 0, speed < 0.5) << speed;
  }
}

TEST(World, HallSensorsSeeTheDisc) {
  World w(LoadOrDie(GripScenario(1.0)));  // paint always fails: contact without a grip
  w.SetAttitudeThrust(0, Hover(w, 0));
  w.SetGripper(0, GripperCommand{true});
  w.Step(1.0);
  SensorSamples s;
  w.TakeSensorSamples(0, &s);
  ASSERT_FALSE(s.gripper.empty());
  const GripperSample& last = s.gripper.back();
  EXPECT_EQ(last.magnet, MagnetState::kOn);
  const GripperOptions g;
  for (double h : last.hall_t) {
    EXPECT_NEAR(h, g.hall_baseline_on_t + g.hall_delta_on_t, 5 * g.hall_noise_std_t);
  }
  // Away from the disc the readings return to the baseline.
  World far(LoadOrDie(GripScenario(1.0, "[10, 10]",
                                   "[{kind: static, color: red, diameter_m: 0.2, position: "
                                   "[10, 10]}]",
                                   "[5, 5, 0.33]")));
  far.SetAttitudeThrust(0, Hover(far, 0));
  far.SetGripper(0, GripperCommand{true});
  far.Step(1.0);
  SensorSamples f;
  far.TakeSensorSamples(0, &f);
  for (double h : f.gripper.back().hall_t) {
    EXPECT_NEAR(h, g.hall_baseline_on_t, 5 * g.hall_noise_std_t);
  }
}

// Five moving discs at 0.5 .. 2.5 m/s, disc i starting at start(i) with heading heading(i).
std::vector<ObjectState> MovingDiscs(const std::function<Eigen::Vector2d(int)>& start,
                                     const std::function<double(int)>& heading) {
  std::vector<ObjectState> objects(5);
  for (int i = 0; i < 5; ++i) {
    objects[i].spec.kind = ObjectKind::kMoving;
    objects[i].spec.speed_mps = 0.5 + 0.5 * i;
    objects[i].p_W << start(i), 0.01;
    objects[i].heading_rad = heading(i);
  }
  return objects;
}

TEST(World, MovingObjectsStayInsideTheArena) {
  // An L-shaped (non-convex) arena and fast, twitchy objects for an hour.
  const Polygon2d arena{{0, 0}, {30, 0}, {30, 10}, {10, 10}, {10, 30}, {0, 30}};
  MovingObjectOptions opt;
  opt.turn_rate_std_radps = 0.8;
  common::Rng rng(3);
  std::vector<ObjectState> objects =
      MovingDiscs([](int i) { return Eigen::Vector2d(5.0, 5.0 + 4.0 * i); },
                  [](int i) { return static_cast<double>(i); });
  double travelled = 0.0;
  for (int k = 0; k < 3600 * 100; ++k) {
    for (auto& o : objects) {
      const Eigen::Vector3d before = o.p_W;
      StepMovingObject(opt, arena, 0.01, rng, &o);
      travelled += (o.p_W - before).norm();
      ASSERT_TRUE(Contains(arena, o.p_W.head<2>())) << k;
      ASSERT_GE(DistanceToBoundary(arena, o.p_W.head<2>()), 0.5 * o.spec.diameter_m);
    }
  }
  EXPECT_GT(travelled, 0.9 * 3600 * (0.5 + 1.0 + 1.5 + 2.0 + 2.5));  // they keep moving
}

// Obstacles stop moving discs like the boundary does: an hour of five discs wandering around a
// 10 m box and a pole never overlaps either, and they keep moving (they turn away).
TEST(World, MovingDiscsNeverPassThroughObstacles) {
  const Polygon2d arena{{0, 0}, {30, 0}, {30, 30}, {0, 30}};
  BoxObstacle box;
  box.center_m = Eigen::Vector3d(15, 15, 5);
  box.size_m = Eigen::Vector3d(6, 4, 10);
  box.yaw_rad = 0.4;
  CylinderObstacle pole;
  pole.center_m = Eigen::Vector2d(7, 22);
  pole.radius_m = 0.5;
  pole.height_m = 8.0;
  const Obstacles obstacles({box}, {pole});
  MovingObjectOptions opt;
  opt.turn_rate_std_radps = 0.8;
  common::Rng rng(5);
  std::vector<ObjectState> objects =
      MovingDiscs([](int i) { return Eigen::Vector2d(4.0 + 5.0 * i, 4.0); },
                  [](int i) { return 1.0 + 0.2 * i; });
  double travelled = 0.0, closest = 1e9;
  for (int k = 0; k < 3600 * 100; ++k) {
    for (auto& o : objects) {
      const Eigen::Vector3d before = o.p_W;
      StepMovingObject(opt, arena, 0.01, rng, &o, &obstacles);
      travelled += (o.p_W - before).norm();
      const double d = obstacles.Distance(o.p_W);
      closest = std::min(closest, d);
      ASSERT_GE(d, 0.5 * o.spec.diameter_m) << k;
      ASSERT_GE(DistanceToBoundary(arena, o.p_W.head<2>()), 0.5 * o.spec.diameter_m);
    }
  }
  EXPECT_GT(travelled, 0.8 * 3600 * (0.5 + 1.0 + 1.5 + 2.0 + 2.5));
  EXPECT_LT(closest, 1.5);  // they did come near the obstacles
}

TEST(World, MbzircMovingDiscsMoveAtTheirSpeedInsideTheArena) {
  const auto r = LoadScenarioFile(kDir + "mbzirc2017.yaml");
  ASSERT_TRUE(r.ok()) << r.ErrorText();
  World w(*r.scenario);
  std::vector<Eigen::Vector3d> start;
  for (const auto& o : w.objects()) start.push_back(o.p_W);
  w.Step(60.0);
  for (const auto& o : w.objects()) {
    EXPECT_TRUE(Contains(w.scenario().boundary, o.p_W.head<2>()));
    if (o.spec.kind == ObjectKind::kMoving) {
      EXPECT_NEAR(o.v_W.norm(), 0.28, 1e-9);
      EXPECT_GT((o.p_W - start[o.id]).norm(), 3.0);
    } else {
      EXPECT_EQ(o.p_W, start[o.id]);
    }
  }
}

TEST(World, SensorRatesAndStampsFromTheWorld) {
  const auto r = LoadScenarioFile(kDir + "single_static.yaml");
  ASSERT_TRUE(r.ok());
  World w(*r.scenario);
  w.SetAttitudeThrust(0, Hover(w, 0));
  SensorSamples s;
  for (int k = 0; k < 100; ++k) {
    w.Step(0.1);
    w.TakeSensorSamples(0, &s);
  }
  // 10 s of samples (the last ones still in flight are not delivered yet).
  EXPECT_NEAR(static_cast<double>(s.imu.size()), 2000.0, 1.0);
  EXPECT_NEAR(static_cast<double>(s.magnetometer.size()), 500.0, 1.0);
  EXPECT_NEAR(static_cast<double>(s.vio.size()), 199.0, 1.0);
  EXPECT_NEAR(static_cast<double>(s.gps.size()), 99.0, 1.0);
  EXPECT_NEAR(static_cast<double>(s.battery.size()), 100.0, 1.0);
  EXPECT_NEAR(static_cast<double>(s.gripper.size()), 500.0, 1.0);
  for (size_t i = 1; i < s.imu.size(); ++i) ASSERT_GT(s.imu[i].stamp_ns, s.imu[i - 1].stamp_ns);
  for (const auto& g : s.gps) {
    EXPECT_LE(g.deliver_ns, w.now_ns());
    EXPECT_NEAR(g.position.latitude_deg, 24.4175, 0.001);
    EXPECT_EQ(g.mode, GpsFixMode::kFix);
  }
  // Resting on the ground the accelerometer reads +g up.
  EXPECT_NEAR(s.imu.back().accel_B_mps2.z(), kGravity, 0.2);
}

TEST(World, ScenarioEventsDriveFaults) {
  const auto r = LoadScenarioFile(kDir + "two_agents_small.yaml");
  ASSERT_TRUE(r.ok()) << r.ErrorText();
  World w(*r.scenario);
  SensorSamples s1, s2;
  while (w.now_s() < 160.0) {
    w.Step(0.5);
    w.TakeSensorSamples(0, &s1);
    w.TakeSensorSamples(1, &s2);
  }
  int float_count = 0;
  for (const auto& g : s1.gps) {
    const double t = g.stamp_ns * 1e-9;
    if (g.mode == GpsFixMode::kFloat) {
      ++float_count;
      EXPECT_GE(t, 60.0 - 1e-9);
      EXPECT_LT(t, 90.0 + 1e-9);
    }
  }
  EXPECT_NEAR(float_count, 300, 2);  // 30 s at 10 Hz
  int vio_in_outage = 0;
  for (const auto& v : s2.vio) {
    const double t = v.stamp_ns * 1e-9;
    if (t >= 150.0 && t < 153.0) ++vio_in_outage;
  }
  EXPECT_EQ(vio_in_outage, 0);
  EXPECT_NEAR(static_cast<double>(s2.gps.size()), 160 * 5.0, 2.0);  // mav2 overrides 5 Hz
}

TEST(World, PoleCollisionCrashesTheVehicle) {
  const std::string yaml =
      "name: pole\narena: {boundary: [[0, 0], [20, 0], [20, 20], [0, 20]]}\n"
      "drop_zone: {center: [2, 2], size: [2, 2]}\n"
      "agents: [{id: mav1, start: [5, 10, 3]}]\nobjects: []\n"
      "obstacles: [{cylinder: {center: [9, 10], radius_m: 0.2, height_m: 6}}]\n";
  World w(LoadOrDie(yaml));
  AttitudeThrustInput u = Hover(w, 0);
  u.pitch_rad = 0.2;  // accelerate towards +x, into the pole
  u.thrust_n /= std::cos(0.2);
  w.SetAttitudeThrust(0, u);
  w.Step(6.0);
  EXPECT_TRUE(w.vehicle_state(0).crashed);
  ASSERT_EQ(w.score().collisions.size(), 1u);
  EXPECT_EQ(w.score().collisions[0].what, "obstacle");
  ASSERT_EQ(w.score().crashes.size(), 1u);
  EXPECT_NE(w.score().crashes[0].reason.find("obstacle"), std::string::npos);
  EXPECT_LT(w.vehicle_state(0).p_WB.x(), 9.0);
  EXPECT_TRUE(w.finished());  // all vehicles crashed
}

TEST(World, VehicleContactCrashesBothAndSeparationIsTracked) {
  const std::string yaml =
      "name: meet\narena: {boundary: [[0, 0], [20, 0], [20, 20], [0, 20]]}\n"
      "drop_zone: {center: [2, 2], size: [2, 2]}\n"
      "agents: [{id: a, start: [5, 10, 3]}, {id: b, start: [15, 10, 3], start_yaw_rad: 3.14159}]\n"
      "objects: []\n";
  World w(LoadOrDie(yaml));
  EXPECT_NEAR(w.score().min_separation_m, 10.0, 1e-9);
  for (int i = 0; i < 2; ++i) {
    AttitudeThrustInput u = Hover(w, i);
    u.pitch_rad = 0.15;  // both fly forward, towards each other
    u.thrust_n /= std::cos(0.15);
    w.SetAttitudeThrust(i, u);
  }
  w.Step(8.0);
  EXPECT_TRUE(w.vehicle_state(0).crashed);
  EXPECT_TRUE(w.vehicle_state(1).crashed);
  ASSERT_EQ(w.score().collisions.size(), 1u);
  EXPECT_EQ(w.score().collisions[0].other_agent, 1);
  EXPECT_LT(w.score().min_separation_m, 1.0);
  EXPECT_LT(w.score().min_separation_airborne_m, 1.0);
  EXPECT_EQ(w.score().crashes.size(), 2u);
}

TEST(World, SameSeedSameTruthDifferentSeedDifferentNoise) {
  const auto r = LoadScenarioFile(kDir + "mbzirc2017.yaml");
  ASSERT_TRUE(r.ok());
  auto run = [&](uint64_t seed, std::vector<double>* trace, SensorSamples* samples) {
    World w(*r.scenario, seed);
    for (int k = 0; k < 400; ++k) {
      const double t = w.now_s();
      for (int i = 0; i < w.num_agents(); ++i) {
        AttitudeThrustInput u = Hover(w, i);
        u.thrust_n *= t < 3.0 ? 1.15 : 1.0;  // take off, then hover in the gusts
        u.roll_rad = 0.05 * std::sin(t + i);
        w.SetAttitudeThrust(i, u);
        w.SetGripper(i, GripperCommand{k % 200 < 100});
      }
      w.Step(0.025);
      w.TakeSensorSamples(0, samples);
      for (int i = 0; i < w.num_agents(); ++i) {
        const auto& s = w.vehicle_state(i);
        trace->insert(trace->end(), {s.p_WB.x(), s.p_WB.y(), s.p_WB.z(), s.q_WB.w()});
      }
      for (const auto& o : w.objects()) trace->insert(trace->end(), {o.p_W.x(), o.p_W.y()});
    }
  };
  std::vector<double> a, b, c;
  SensorSamples sa, sb, sc;
  run(1, &a, &sa);
  run(1, &b, &sb);
  run(2, &c, &sc);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a, b);  // bit for bit
  ASSERT_EQ(sa.imu.size(), sb.imu.size());
  for (size_t i = 0; i < sa.imu.size(); ++i)
    ASSERT_EQ(sa.imu[i].accel_B_mps2, sb.imu[i].accel_B_mps2);
  EXPECT_NE(a, c);  // different wind and moving-object paths
  EXPECT_NE(sa.imu[10].accel_B_mps2, sc.imu[10].accel_B_mps2);
}

TEST(World, CameraPoseLooksDown) {
  const auto r = LoadScenarioFile(kDir + "single_static.yaml");
  ASSERT_TRUE(r.ok());
  World w(*r.scenario);
  const Eigen::Isometry3d t_wc = w.T_WC(0);
  // Optical z points down; image "up" (-y_C) points along body forward (+x_B = +x_W at yaw 0).
  EXPECT_LT((t_wc.linear().col(2) - Eigen::Vector3d(0, 0, -1)).norm(), 1e-12);
  EXPECT_LT((-t_wc.linear().col(1) - Eigen::Vector3d(1, 0, 0)).norm(), 1e-12);
  EXPECT_NEAR(t_wc.linear().determinant(), 1.0, 1e-12);
  const auto discs = w.RenderDiscs();
  ASSERT_EQ(discs.size(), 1u);
  EXPECT_EQ(discs[0].color, "red");
  EXPECT_DOUBLE_EQ(discs[0].diameter_m, 0.2);
  EXPECT_FALSE(discs[0].carried);
}

TEST(World, ExportsObstaclesAsOctomap) {
  const auto r = LoadScenarioFile(kDir + "mbzirc2017.yaml");
  ASSERT_TRUE(r.ok());
  World w(*r.scenario);
  const std::string path = std::string(MAGPIE_BINARY_DIR) + "/mbzirc2017_test.bt";
  std::string error;
  size_t voxels = 0;
  ASSERT_TRUE(w.ExportOctomap(path, &error, 0.0, &voxels)) << error;
  EXPECT_GT(voxels, 100u);
  octomap::OcTree tree(path);
  EXPECT_DOUBLE_EQ(tree.getResolution(), 0.2);
  const octomap::OcTreeNode* pole = tree.search(30.0, 30.0, 3.0);
  ASSERT_NE(pole, nullptr);
  EXPECT_TRUE(tree.isNodeOccupied(pole));
  const octomap::OcTreeNode* tower = tree.search(88.5, 30.0, 1.0);
  ASSERT_NE(tower, nullptr);
  EXPECT_TRUE(tree.isNodeOccupied(tower));
  EXPECT_EQ(tree.search(45.0, 30.0, 3.0), nullptr);  // open air is unknown (not surveyed)
  std::remove(path.c_str());
  EXPECT_FALSE(w.ExportOctomap("/nonexistent/dir/x.bt", &error));
  EXPECT_FALSE(error.empty());
}

TEST(World, BatteryDrainsWithFlight) {
  const auto r = LoadScenarioFile(kDir + "single_static.yaml");
  ASSERT_TRUE(r.ok());
  World w(*r.scenario);
  w.Step(1.0);  // motors idle on the ground: avionics only
  EXPECT_NEAR(w.battery(0).current_a(), 40.0 / w.battery(0).voltage_v(), 1e-6);
  const double idle_current = w.battery(0).current_a();
  AttitudeThrustInput u = Hover(w, 0);
  u.thrust_n *= 1.05;
  w.SetAttitudeThrust(0, u);
  w.Step(5.0);
  EXPECT_FALSE(w.vehicle_state(0).on_ground);
  EXPECT_GT(w.battery(0).current_a(), idle_current + 10.0);
  EXPECT_LT(w.battery(0).soc(), 1.0);
}

TEST(World, StepKeepsExactTime) {
  const auto r = LoadScenarioFile(kDir + "single_static.yaml");
  ASSERT_TRUE(r.ok());
  World w(*r.scenario);
  for (int i = 0; i < 1000; ++i) w.Step(0.001);
  EXPECT_EQ(w.now_ns(), 1'000'000'000);
  w.Step(0.0035);  // one step now, the remainder carried over
  EXPECT_EQ(w.now_ns(), 1'002'500'000);
  w.Step(0.0015);
  EXPECT_EQ(w.now_ns(), 1'005'000'000);
  w.StepTo(2'000'000'000);
  EXPECT_EQ(w.now_ns(), 2'000'000'000);
  w.Step(std::nan(""));
  EXPECT_EQ(w.now_ns(), 2'000'000'000);
}

TEST(World, HoverControllerHoldsThreeMavsInGustyWind) {
  const auto r = LoadScenarioFile(kDir + "mbzirc2017.yaml");
  ASSERT_TRUE(r.ok());
  World w(*r.scenario);
  std::vector<HoverController> controllers(w.num_agents());
  std::vector<Eigen::Vector3d> refs;
  for (int i = 0; i < w.num_agents(); ++i) {
    refs.push_back(w.vehicle_state(i).p_WB + Eigen::Vector3d(0, 0, 5));
  }
  double max_error_after_20s = 0.0;
  while (w.now_s() < 60.0) {
    for (int i = 0; i < w.num_agents(); ++i) {
      w.SetAttitudeThrust(
          i, controllers[i].Compute(w.vehicle_state(i), w.vehicle(i).params().mass_kg, refs[i],
                                    1.5708, 0.01));
    }
    w.Step(0.01);
    if (w.now_s() > 20.0) {
      for (int i = 0; i < w.num_agents(); ++i) {
        max_error_after_20s =
            std::max(max_error_after_20s, (w.vehicle_state(i).p_WB - refs[i]).norm());
      }
    }
  }
  EXPECT_LT(max_error_after_20s, 0.5);  // 2 m/s mean wind with 0.5 m/s gusts
  EXPECT_TRUE(w.score().crashes.empty());
  EXPECT_TRUE(w.score().collisions.empty());
  EXPECT_GT(w.score().min_separation_airborne_m, 5.0);
  EXPECT_LT(w.battery(0).soc(), 0.95);
}

TEST(World, ShaftRetractsSoTheCarriedDiscNeverGoesBelowTheGround) {
  World w(LoadOrDie(GripScenario(0.0, "[2, 2]")));
  w.SetAttitudeThrust(0, Hover(w, 0));
  w.SetGripper(0, GripperCommand{true});
  w.Step(0.5);
  ASSERT_EQ(w.gripper(0).held_object(), 0);
  AttitudeThrustInput sink = Hover(w, 0, 0.1);
  sink.thrust_n *= 0.95;  // settle onto the ground carrying the disc
  w.SetAttitudeThrust(0, sink);
  w.Step(3.0);
  EXPECT_TRUE(w.vehicle_state(0).on_ground);
  EXPECT_FALSE(w.vehicle_state(0).crashed);
  const ObjectState& o = w.objects()[0];
  EXPECT_EQ(o.status, ObjectStatus::kCarried);
  EXPECT_GE(o.p_W.z(), o.spec.thickness_m - 1e-12);
  const double nominal_face_z = w.vehicle_state(0).p_WB.z() + GripperOptions().p_BG_m.z();
  EXPECT_LT(nominal_face_z, 0.0);  // the extended shaft would reach below the ground
  EXPECT_NEAR(w.gripper_retraction_m(0), o.spec.thickness_m - nominal_face_z, 1e-9);
  EXPECT_LE(w.gripper_retraction_m(0), GripperOptions().shaft_travel_m);
}

TEST(World, ReportJsonCarriesScoreAndAchievedRates) {
  const auto r = LoadScenarioFile(kDir + "two_agents_small.yaml");
  ASSERT_TRUE(r.ok());
  World w(*r.scenario);
  SensorSamples s;
  for (int k = 0; k < 100; ++k) {
    w.Step(0.1);
    for (int i = 0; i < w.num_agents(); ++i) {
      s.clear();
      w.TakeSensorSamples(i, &s);
    }
  }
  EXPECT_EQ(w.sensor_counts(0).imu, 2000);
  EXPECT_EQ(w.sensor_counts(1).gps, 50);  // 5 Hz override: stamps 0 .. 9.8 s delivered
  const std::string json = ReportJson(w);
  EXPECT_NE(json.find("\"scenario\": \"two_agents_small\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"objects_total\": 5"), std::string::npos);
  EXPECT_NE(json.find("\"delivered\": 0"), std::string::npos);
  EXPECT_NE(json.find("\"mav2\": {"), std::string::npos);
  EXPECT_NE(json.find("\"imu\": 200,"), std::string::npos) << json;
  EXPECT_NE(json.find("\"gps\": 5,"), std::string::npos) << json;
  EXPECT_NE(json.find("\"min_separation_airborne_m\": null"), std::string::npos);  // on ground
  int depth = 0;
  for (const char c : json) {
    depth += (c == '{' || c == '[') - (c == '}' || c == ']');
    ASSERT_GE(depth, 0);
  }
  EXPECT_EQ(depth, 0);
}

TEST(World, DeadHallSensorsReadZero) {
  const std::string yaml = GripScenario(1.0) + "";
  auto scenario = LoadOrDie(yaml);
  scenario.agents[0].gripper.hall_dead_probability = 1.0;
  World w(scenario);
  w.SetAttitudeThrust(0, Hover(w, 0));
  w.SetGripper(0, GripperCommand{true});
  w.Step(1.0);
  SensorSamples s;
  w.TakeSensorSamples(0, &s);
  ASSERT_FALSE(s.gripper.empty());
  for (double h : s.gripper.back().hall_t)
    EXPECT_NEAR(h, 0.0, 5 * GripperOptions().hall_noise_std_t);
  int dead = 0;
  GripperOptions half;
  half.hall_dead_probability = 0.5;
  for (uint64_t seed = 0; seed < 100; ++seed) {
    Gripper g(half, seed);
    for (bool d : g.hall_dead()) dead += d;
  }
  EXPECT_NEAR(dead / 400.0, 0.5, 0.08);
}

TEST(World, SurvivesDegenerateProgrammaticScenarios) {
  // Not from the loader: no boundary, no agents. Nothing to do, but nothing may crash.
  Scenario empty;
  World w(empty);
  w.Step(1.0);
  EXPECT_EQ(w.num_agents(), 0);
  EXPECT_EQ(w.now_ns(), 1'000'000'000);
  SensorSamples s;
  w.TakeSensorSamples(0, &s);  // out of range: ignored
  w.SetAttitudeThrust(3, AttitudeThrustInput{});
  EXPECT_EQ(s.total(), 0u);
  // An agent with a NaN start and an event for a missing agent.
  Scenario bad = LoadOrDie(GripScenario(0.0));
  bad.agents[0].start = Eigen::Vector3d(std::nan(""), 0.0, 1.0);
  ScenarioEvent e;
  e.agent = 7;
  bad.events.push_back(e);
  World wb(bad);
  AttitudeThrustInput u;
  u.thrust_n = std::nan("");
  wb.SetAttitudeThrust(0, u);
  wb.Step(1.0);
  EXPECT_EQ(wb.now_ns(), 1'000'000'000);
  EXPECT_GT(wb.vehicle(0).rejected_inputs(), 1);  // the NaN start and the NaN commands
  EXPECT_TRUE(wb.vehicle_state(0).p_WB.allFinite());
  EXPECT_FALSE(ReportJson(wb).empty());
}

}  // namespace
}  // namespace magpie::sim
