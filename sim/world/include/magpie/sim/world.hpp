// The simulated world: vehicles, wind, batteries, sensors, objects, gripper, obstacles and
// scoring, built from a validated Scenario and a seed and advanced deterministically.
//
// Per physics step (1 / scenario.physics_rate_hz):
//   1. wind advances; each vehicle integrates its held AttitudeThrustInput (motors cut when the
//      battery is depleted) with its payload; batteries drain;
//   2. obstacle and vehicle-vehicle contacts are detected (crash; counted once per contact);
//   3. grippers switch; attachment and release are decided; objects move / ride / fall;
//   4. time advances; scenario events due by the new time are applied (GPS mode, multipath
//      jump, VIO outage or divergence); every sensor samples if due at the new time.
// Same scenario + seed + inputs => the same truth trajectory, bit for bit.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "magpie/common/geodesy.hpp"
#include "magpie/sim/battery.hpp"
#include "magpie/sim/gripper.hpp"
#include "magpie/sim/multicopter.hpp"
#include "magpie/sim/objects.hpp"
#include "magpie/sim/obstacles.hpp"
#include "magpie/sim/scenario.hpp"
#include "magpie/sim/sensors.hpp"
#include "magpie/sim/wind.hpp"

namespace magpie::sim {

// Everything an agent's drivers would publish, delivered by now (stamp = measurement time).
struct SensorSamples {
  std::vector<ImuSample> imu;
  std::vector<MagnetometerSample> magnetometer;
  std::vector<VioSample> vio;
  std::vector<GpsSample> gps;
  std::vector<BatterySample> battery;
  std::vector<GripperSample> gripper;
  void clear();
  size_t total() const;
};

// Samples handed out by TakeSensorSamples so far, per sensor (for achieved-rate reports).
struct SensorCounts {
  int64_t imu = 0, magnetometer = 0, vio = 0, gps = 0, battery = 0, gripper = 0;
};

// What a camera renderer needs about one disc.
struct RenderDisc {
  int id = 0;
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();  // centre of the top face
  Eigen::Vector3d normal_W = Eigen::Vector3d::UnitZ();
  double diameter_m = 0.2;
  std::string color;
  bool carried = false;
  int carrier = -1;
};

struct DeliveryRecord {
  int object_id = 0;
  std::string color;
  ObjectKind kind = ObjectKind::kStatic;
  int agent = -1;    // who released it
  double t_s = 0.0;  // when it landed in the drop box
};

struct CollisionRecord {
  double t_s = 0.0;
  int agent = -1;
  int other_agent = -1;  // -1: an obstacle
  std::string what;
};

struct CrashRecord {
  double t_s = 0.0;
  int agent = -1;
  std::string reason;
};

struct Score {
  std::map<std::string, int> delivered_by_color;
  std::map<std::string, int> delivered_by_kind;  // "static" / "moving"
  std::vector<DeliveryRecord> deliveries;
  int objects_total = 0;
  int objects_dropped_outside = 0;  // released, landed outside the box
  int grasp_attempts = 0;
  int grasp_failures = 0;  // attempts the paint layer defeated
  std::vector<CollisionRecord> collisions;
  std::vector<CrashRecord> crashes;
  double mission_time_s = 0.0;             // time of the last delivery (or now if none yet)
  double min_separation_m = 1e9;           // between any two vehicles' centres, ever
  double min_separation_airborne_m = 1e9;  // counted only while both are off the ground
  int delivered() const { return static_cast<int>(deliveries.size()); }
};

class World {
public:
  // `scenario` must come from LoadScenario* (validated). `seed` drives every random process
  // (sensor noise, wind, moving objects, paint failures); object placement was already done
  // from the scenario seed when it was loaded.
  World(const Scenario& scenario, uint64_t seed);
  explicit World(const Scenario& scenario) : World(scenario, scenario.seed) {}
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  // Commands, held until replaced. Non-finite inputs are rejected by the vehicle and counted.
  void SetAttitudeThrust(int agent, const AttitudeThrustInput& input);
  void SetGripper(int agent, const GripperCommand& command);

  // Advances the requested time by dt_s and runs every physics step that fits: now_ns() trails
  // the requested time by less than one physics step, so any sequence of Step() calls keeps
  // exact time (e.g. 1000 x Step(0.001) = 400 steps of 2.5 ms = 1 s).
  void Step(double dt_s);
  // Runs physics steps while now_ns() + physics_step_ns() <= t_ns (lockstep executors).
  void StepTo(int64_t t_ns);
  // One physics step.
  void StepOnce();

  int64_t now_ns() const { return now_ns_; }
  double now_s() const { return now_ns_ * 1e-9; }
  int64_t physics_step_ns() const { return step_ns_; }
  bool time_limit_reached() const { return now_s() >= scenario_.time_limit_s; }
  // All objects delivered, every vehicle crashed, or the time limit.
  bool finished() const;

  int num_agents() const { return static_cast<int>(agents_.size()); }
  const std::string& agent_id(int agent) const { return scenario_.agents[agent].id; }
  int AgentIndex(const std::string& id) const { return scenario_.AgentIndex(id); }

  // Sensor samples whose deliver_ns <= now, appended to *out, oldest first per sensor.
  void TakeSensorSamples(int agent, SensorSamples* out);
  const SensorCounts& sensor_counts(int agent) const;

  // On-demand faults (also scheduled by scenario events).
  void SetGpsMode(int agent, GpsFixMode mode);
  void InjectGpsJump(int agent, const Eigen::Vector3d& offset_W_m, double duration_s);
  void SetVioOutage(int agent, bool outage);
  void SetVioDivergence(int agent, bool diverging);
  // The gripper ignores EPM pulses while failed (its state stays as it was).
  void SetGripperFailure(int agent, bool failed);

  // Truth (evaluation and plots only; never for agents).
  const MulticopterState& vehicle_state(int agent) const;
  VehicleTruth truth(int agent) const;
  const Multicopter& vehicle(int agent) const;
  const Battery& battery(int agent) const;
  const Gripper& gripper(int agent) const;
  const VioModel& vio(int agent) const;
  Eigen::Vector3d wind_W_mps() const { return wind_.wind_W_mps(); }
  const std::vector<ObjectState>& objects() const { return objects_; }
  const Obstacles& obstacles() const { return obstacles_; }
  const Scenario& scenario() const { return scenario_; }
  const common::LocalEnuFrame& enu() const { return enu_; }

  // For the renderer: camera pose T_WC (optical frame) and magnet face position per agent, and
  // every disc not yet delivered.
  Eigen::Isometry3d T_WC(int agent) const;
  // Magnet face in W: shaft extended, or pushed up (by at most shaft_travel_m) where the face
  // would be below the ground, the disc under it, or (when holding a disc) the disc's bottom.
  Eigen::Vector3d p_WG(int agent) const;
  std::vector<RenderDisc> RenderDiscs() const;
  // How far the gripper shaft is pushed up (0 .. shaft_travel_m) [m], for drawing it.
  double gripper_retraction_m(int agent) const;
  // Flat clutter for the camera (never picked, never collides).
  const std::vector<DistractorSpec>& distractors() const { return scenario_.distractors; }

  const Score& score() const { return score_; }

  // Exports the static obstacles as OctoMap .bt at the scenario's resolution (or the given one).
  bool ExportOctomap(const std::string& path, std::string* error, double resolution_m = 0.0,
                     size_t* occupied_voxels = nullptr) const;

private:
  struct Agent;
  void ApplyEvents();
  void StepObjects(double dt_s);
  void UpdateContacts();
  FerrousContact NearestContact(int agent, int* object_id, bool* eligible) const;
  void StepGrippers(double dt_s);
  void SampleSensors();

  Scenario scenario_;
  common::LocalEnuFrame enu_;
  Obstacles obstacles_;
  WindModel wind_;
  std::vector<std::unique_ptr<Agent>> agents_;
  std::vector<ObjectState> objects_;
  common::Rng object_rng_;
  int64_t now_ns_ = 0;
  int64_t requested_ns_ = 0;
  int64_t step_ns_;
  double dt_s_;
  size_t next_event_ = 0;
  std::vector<std::pair<int64_t, std::pair<int, int>>> pending_restores_;  // (t, (agent, kind))
  Score score_;
};

}  // namespace magpie::sim
