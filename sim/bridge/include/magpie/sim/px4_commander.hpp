// The simulator as a PX4 (v1.15) on the wire (`fcu: px4`, docs/sim.md "PX4 mode"): an emulated
// PX4 commander for one vehicle, as a plain class on the simulated clock (no DDS; SimBridge
// feeds it the px4_msgs it receives and publishes what it answers).
//
// What it emulates:
//  - the offboard signal: an OffboardControlMode with attitude = true (the one setpoint kind
//    emulated) no older than offboard_loss_timeout_s (PX4 COM_OF_LOSS_T) makes offboard
//    "available" (PX4's OffboardChecks);
//  - VehicleCommand, each answered by a VehicleCommandAck with PX4's result codes:
//    DO_SET_MODE (176) to offboard (param1 custom-mode flag, param2 = 6): ACCEPTED with the
//    signal, TEMPORARILY_REJECTED without it or during a failsafe; other modes and commands
//    UNSUPPORTED (the emulation flies offboard only). COMPONENT_ARM_DISARM (400): arm ACCEPTED
//    (TEMPORARILY_REJECTED when crashed, or in offboard without the signal), disarm ACCEPTED on
//    the ground or forced (param2 = 21196), TEMPORARILY_REJECTED in the air; param1 not 0/1 or a
//    non-finite param: DENIED. A command for another system is ignored (no ack), as PX4 does.
//  - VehicleStatus (arming_state, nav_state, nav_state_user_intention, failsafe, ...);
//  - the offboard-loss failsafe: the simulator's FcuFailsafe (fcu_failsafe.hpp) on the
//    heartbeat, hold (nav_state AUTO_LOITER, failsafe) for hold_s, land (AUTO_LAND), disarm
//    on touchdown; back to offboard when the stream has been steady for resume_s (and above
//    min_resume_height_m, or on the ground, disarmed: the companion arms again);
//  - the land detector's auto-disarm: armed on the ground with thrust below
//    land_low_thrust_fraction of hover for disarm_land_s (COM_DISARM_LAND, LNDMC_LOW_T_THR);
//  - the attitude controller's input: VehicleAttitudeSetpoint (NED/FRD, normalised thrust) ->
//    the world's AttitudeThrustInput (ENU/FLU roll, pitch, thrust in newtons through `thrust`;
//    yaw rate = yaw_sp_move_rate + yaw_p * (yaw of q_d - yaw), PX4 MC_YAW_P).
// Bad input (a non-finite or non-rotation q_d, upward-negative thrust, NaN params) is rejected and
// counted, never applied: the last valid setpoint is held.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "magpie/px4/setpoint.hpp"
#include "magpie/sim/fcu_failsafe.hpp"
#include "magpie/sim/multicopter.hpp"

namespace magpie::sim {

struct Px4CommanderOptions {
  double offboard_loss_timeout_s = 1.0;  // COM_OF_LOSS_T, [0.01, 10] s
  FcuFailsafeOptions failsafe;           // hold_s, land_speed_mps, resume_s, ... (its
                                         // command_timeout_s is replaced by the one above)
  px4::ThrustMapping thrust;             // the FCU's hover thrust (MPC_THR_HOVER) and its newtons
  double yaw_p = 2.8;                    // MC_YAW_P [1/s], [0, 20]
  double disarm_land_s = 2.0;            // COM_DISARM_LAND, (0, 60] s
  double land_low_thrust_fraction = 0.3; // LNDMC_LOW_T_THR: "low thrust" below this x hover, [0, 1]
  uint8_t system_id = 1;                 // MAV_SYS_ID
  uint8_t component_id = 1;
  std::string Validate() const;
};

// The fields of an incoming VehicleCommand the commander reads.
struct Px4CommandIn {
  uint32_t command = 0;
  float param1 = 0, param2 = 0, param3 = 0, param4 = 0;
  double param5 = 0, param6 = 0;
  float param7 = 0;
  uint8_t target_system = 0, target_component = 0, source_system = 0;
  uint16_t source_component = 0;
};

struct Px4AckOut {
  uint32_t command = 0;
  uint8_t result = 0;
  uint8_t result_param1 = 0;
  uint8_t target_system = 0;
  uint16_t target_component = 0;
};

struct Px4StatusOut {
  uint64_t armed_time_us = 0, takeoff_time_us = 0, nav_state_timestamp_us = 0;
  uint8_t arming_state = 1;  // DISARMED
  uint8_t latest_arming_reason = 0, latest_disarming_reason = 0;
  uint8_t nav_state = 2;                 // POSCTL until the companion asks for offboard
  uint8_t nav_state_user_intention = 2;
  bool failsafe = false;
  bool pre_flight_checks_pass = true;
};

struct Px4CommanderCounters {
  uint64_t heartbeats = 0, heartbeats_unsupported = 0;
  uint64_t setpoints = 0, setpoints_rejected = 0;
  uint64_t commands = 0, commands_rejected = 0, commands_ignored = 0;
  uint64_t failsafes = 0, resumptions = 0, auto_disarms = 0;
};

class Px4Commander {
 public:
  explicit Px4Commander(const Px4CommanderOptions& options = {});

  // OffboardControlMode flags at now_ns.
  void OnOffboardControlMode(int64_t now_ns, bool position, bool velocity, bool acceleration,
                             bool attitude, bool body_rate, bool thrust_and_torque,
                             bool direct_actuator);
  // VehicleAttitudeSetpoint; false (counted) when rejected.
  bool OnAttitudeSetpoint(int64_t now_ns, const px4::AttitudeSetpoint& s);
  // VehicleCommand; the ack to publish, or nothing (another system's command).
  std::optional<Px4AckOut> OnCommand(int64_t now_ns, const Px4CommandIn& c,
                                     const MulticopterState& estimate);

  // One physics step: the vehicle's input (*out always set). estimate: the FCU's own estimate
  // (the vehicle state, as fcu_failsafe.hpp explains); mass_kg without payload, for hold/land.
  void Step(int64_t now_ns, const MulticopterState& estimate, double mass_kg, double ground_z_m,
            AttitudeThrustInput* out);

  const Px4StatusOut& status() const { return status_; }
  // True once after each change of the status (SimBridge publishes it at once).
  bool TakeStatusChanged();
  bool ever_heard() const { return last_heartbeat_ns_ >= 0; }
  bool offboard_available(int64_t now_ns) const;
  FcuMode failsafe_mode() const { return failsafe_.mode(); }
  const Px4CommanderCounters& counters() const { return counters_; }
  // One line per change (mode, arming, failsafe), for the log.
  std::vector<std::string> TakeEvents();

 private:
  void Arm(int64_t now_ns, uint8_t reason);
  void Disarm(int64_t now_ns, uint8_t reason);
  void SetNavState(int64_t now_ns, uint8_t nav_state, bool failsafe);

  Px4CommanderOptions options_;
  FcuFailsafe failsafe_;
  Px4StatusOut status_;
  bool status_changed_ = true;
  Px4CommanderCounters counters_;
  std::vector<std::string> events_;
  int64_t last_heartbeat_ns_ = -1;  // last valid (attitude) heartbeat
  std::optional<px4::DecodedSetpoint> setpoint_;
  int64_t low_thrust_since_ns_ = -1;
  bool airborne_since_arming_ = false;
};

}  // namespace magpie::sim
