// Electropermanent-magnet (EPM) gripper with four Hall sensors, as on ETH's MBZIRC Neos.
//
// The EPM is switched by a current pulse: a transition (off -> on or on -> off) takes
// transition_time_s, and no power is drawn while holding. The magnet face G sits on a passively
// retractable shaft at p_BG_m in the body frame (fully extended) and can be pushed up by
// shaft_travel_m. Four Hall sensors sit around the magnet at hall_radius_m (at +x, +y, -x, -y of
// the body frame); each reads a baseline flux density that depends on the magnet state, changed
// by a ferrous disc near the face: reading_i = baseline + delta * coverage_i * exp(-gap / decay)
// + noise, where coverage_i in [0, 1] is how much of the disc lies under sensor i.
//
// Attachment (decided by the World, which knows the objects): the magnet is fully on, the face
// touches a disc (gap <= contact_tolerance_m, horizontal offset <= attach_offset_fraction *
// radius) and the relative speed is below max_attach_speed_mps. Each time these conditions
// become true is one attempt, which fails with paint_failure_probability (the paint layer,
// as it happened at MBZIRC). Release: the carried disc drops when the magnet finishes turning
// off.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "magpie/common/rng.hpp"
#include "magpie/sim/sensors.hpp"

namespace magpie::sim {

enum class MagnetState { kOff = 0, kTurningOn = 1, kOn = 2, kTurningOff = 3 };
const char* MagnetStateName(MagnetState state);

struct GripperOptions {
  Eigen::Vector3d p_BG_m{0.0, 0.0, -0.32};  // magnet face, shaft extended, in B [m]
  double shaft_travel_m = 0.15;             // passive retraction, [0, 1]
  double transition_time_s = 0.3;           // EPM switching time, [0, 5]
  double contact_tolerance_m = 0.01;        // gap counted as contact, [0, 0.1]
  double attach_offset_fraction = 0.7;      // max face offset / disc radius, (0, 1]
  double max_attach_speed_mps = 0.5;        // max relative speed at attachment, (0, 10]
  double paint_failure_probability = 0.0;   // chance an attempt fails, [0, 1]
  // Hall sensors.
  double hall_radius_m = 0.03;          // sensor distance from the magnet axis, (0, 0.2]
  double hall_baseline_off_t = 0.5e-3;  // reading with magnet off, no object [T]
  double hall_baseline_on_t = 12.0e-3;  // reading with magnet on, no object [T]
  double hall_delta_off_t = 0.3e-3;     // change with a disc in contact, magnet off [T]
  double hall_delta_on_t = -6.0e-3;     // change with a disc in contact, magnet on [T]
  double hall_decay_m = 0.004;          // gap scale of the change [m], (0, 0.1]
  double hall_noise_std_t = 0.1e-3;     // [T], [0, 0.01]
  // Chance that a Hall sensor is dead for the whole run (reads 0 T + noise: a broken wire, as
  // ETH's contact sensing sometimes failed), drawn per sensor at start, [0, 1].
  double hall_dead_probability = 0.0;
  double rate_hz = 50.0;    // gripper state report rate, [1, 1000]
  double latency_s = 0.01;  // [0, 1]

  std::string Validate() const;
  template <class V>
  void VisitFields(V&& v) {
    v("p_BG_m", p_BG_m);
    v("shaft_travel_m", shaft_travel_m);
    v("transition_time_s", transition_time_s);
    v("contact_tolerance_m", contact_tolerance_m);
    v("attach_offset_fraction", attach_offset_fraction);
    v("max_attach_speed_mps", max_attach_speed_mps);
    v("paint_failure_probability", paint_failure_probability);
    v("hall_radius_m", hall_radius_m);
    v("hall_baseline_off_t", hall_baseline_off_t);
    v("hall_baseline_on_t", hall_baseline_on_t);
    v("hall_delta_off_t", hall_delta_off_t);
    v("hall_delta_on_t", hall_delta_on_t);
    v("hall_decay_m", hall_decay_m);
    v("hall_noise_std_t", hall_noise_std_t);
    v("hall_dead_probability", hall_dead_probability);
    v("rate_hz", rate_hz);
    v("latency_s", latency_s);
  }
};

struct GripperCommand {
  bool magnet_on = false;
};

// What the gripper MCU reports.
struct GripperSample {
  int64_t stamp_ns = 0;
  int64_t deliver_ns = 0;
  MagnetState magnet = MagnetState::kOff;
  std::array<double, 4> hall_t{};  // sensors at +x, +y, -x, -y of B [T]
};

// Where a disc is relative to the magnet face, for the Hall model.
struct FerrousContact {
  bool present = false;
  double gap_m = 1.0;                                    // face to disc top (>= 0)
  Eigen::Vector2d offset_B_m = Eigen::Vector2d::Zero();  // disc centre - face centre, body x-y
  double radius_m = 0.1;
};

class Gripper {
public:
  Gripper(const GripperOptions& options, uint64_t seed);

  void SetCommand(const GripperCommand& command) { command_ = command; }
  const GripperCommand& command() const { return command_; }
  // Advances the magnet state.
  void Step(double dt_s);
  MagnetState magnet() const { return magnet_; }
  // 0 (off) .. 1 (on): fraction of the holding field.
  double magnetization() const;

  // Samples the Hall sensors if due (the World supplies the nearest disc).
  void UpdateSensor(int64_t stamp_ns, const FerrousContact& contact);
  void Pop(int64_t now_ns, std::vector<GripperSample>* out) { line_.Pop(now_ns, out); }
  // Noise-free Hall readings for a contact [T].
  std::array<double, 4> HallReadings(const FerrousContact& contact) const;

  // Attachment bookkeeping (used by the World).
  int held_object() const { return held_object_; }
  void set_held_object(int id) { held_object_ = id; }
  bool attempt_active() const { return attempt_active_; }
  void set_attempt_active(bool active) { attempt_active_ = active; }
  // Random stream for attachment attempts (separate from the sensor noise).
  common::Rng& attempt_rng() { return attempt_rng_; }
  const GripperOptions& options() const { return options_; }
  // Which Hall sensors are dead (drawn at construction).
  const std::array<bool, 4>& hall_dead() const { return hall_dead_; }
  int attempts() const { return attempts_; }
  int failed_attempts() const { return failed_attempts_; }
  void CountAttempt(bool failed) {
    ++attempts_;
    if (failed) ++failed_attempts_;
  }

private:
  GripperOptions options_;
  GripperCommand command_;
  MagnetState magnet_ = MagnetState::kOff;
  double transition_left_s_ = 0.0;
  SampleSchedule schedule_;
  common::Rng rng_;
  common::Rng attempt_rng_;
  DelayLine<GripperSample> line_;
  std::array<bool, 4> hall_dead_{};
  int held_object_ = -1;
  bool attempt_active_ = false;
  int attempts_ = 0;
  int failed_attempts_ = 0;
};

}  // namespace magpie::sim
