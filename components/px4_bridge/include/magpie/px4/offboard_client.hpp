// The companion's side of PX4's offboard protocol, as a plain class on an injected clock (every
// call takes now_ns; no thread, no DDS). The px4_bridge component feeds it what arrives and
// publishes what it returns; every decision is here, where test/px4 reaches it.
//
// While the stack commands (an AttitudeThrustCommand no older than stack_timeout_s):
//  - every command becomes a VehicleAttitudeSetpoint at once (setpoint.hpp: q_d from roll, pitch
//    and the FCU's current yaw, the commanded yaw rate as feed-forward, normalised thrust);
//  - an OffboardControlMode heartbeat (attitude = true) goes out at heartbeat_rate_hz (PX4 needs
//    >= 2 Hz; it fails safe after COM_OF_LOSS_T without one);
//  - after stream_before_switch_s of heartbeats and setpoints it asks for offboard
//    (VEHICLE_CMD_DO_SET_MODE, param1 = 1 custom mode, param2 = 6 offboard), and once PX4's
//    VehicleStatus shows nav_state OFFBOARD and the stack asks for at least arm_thrust_fraction
//    of hover thrust, it arms (VEHICLE_CMD_COMPONENT_ARM_DISARM, param1 = 1);
//  - each VehicleCommand waits for its VehicleCommandAck for ack_timeout_s, then is sent again
//    (confirmation + 1); a rejection (TEMPORARILY_REJECTED, DENIED, FAILED) is retried after
//    retry_interval_s; an accepted command whose effect VehicleStatus does not show within
//    confirm_timeout_s is sent again; after max_attempts the client gives up with a reason
//    (UNSUPPORTED gives up at once) and asks nothing more until the stack stops and starts
//    again.
// When the stack stops, heartbeats and setpoints stop: PX4 then fails safe (hold, land) on its
// own, which is what it must do for a dead companion. While VehicleStatus reports a failsafe the
// client asks for nothing (PX4 has the vehicle) and reports it (fcu_failsafe(), events); when
// the failsafe clears it arms / switches to offboard again if the stack still commands.
// Bad input (a non-finite command, an unknown arming state, an ack for a command not sent) is
// rejected and counted, never turned into a setpoint or a decision.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "magpie/px4/setpoint.hpp"

namespace magpie::px4 {

struct OffboardClientOptions {
  double heartbeat_rate_hz = 10.0;      // OffboardControlMode rate, [2, 100] Hz (PX4: >= 2 Hz)
  double stack_timeout_s = 0.2;         // stack command older than this: stop streaming, (0, 5] s
  double stream_before_switch_s = 1.0;  // stream this long before asking for offboard, [0, 10] s
  double ack_timeout_s = 0.3;           // wait this long for a VehicleCommandAck, (0, 10] s
  double retry_interval_s = 0.5;        // after a rejection, before the next attempt, [0, 10] s
  double confirm_timeout_s = 1.0;       // accepted but not in VehicleStatus after this: again, (0, 10] s
  int max_attempts = 5;                 // per command before giving up, [1, 100]
  double status_timeout_s = 1.5;        // no VehicleStatus this long: FCU link lost, (0, 60] s
  double arm_thrust_fraction = 0.5;     // arm when the stack asks >= this x hover thrust, [0, 2]
  uint8_t target_system = 1;            // PX4's MAV_SYS_ID (1 + instance in multi-vehicle SITL)
  uint8_t target_component = 1;         // autopilot
  uint8_t source_system = 1;            // as px4_ros_com's examples
  uint16_t source_component = 1;
  std::string Validate() const;         // empty when valid
};

// What VehicleStatus says (the fields the client uses).
struct StatusInput {
  uint8_t arming_state = 0;
  uint8_t nav_state = 0;
  uint8_t nav_state_user_intention = 0;
  bool failsafe = false;
  bool pre_flight_checks_pass = false;
};

struct AckInput {
  uint32_t command = 0;
  uint8_t result = 0;
  uint8_t result_param1 = 0;
  uint8_t target_system = 0;      // PX4 sets the command's source_system here
  uint16_t target_component = 0;  // ... and its source_component
};

// A VehicleCommand to publish (the fields the client sets; timestamp by the adapter).
struct CommandOutput {
  uint32_t command = 0;
  float param1 = 0, param2 = 0, param3 = 0, param4 = 0;
  double param5 = 0, param6 = 0;
  float param7 = 0;
  uint8_t target_system = 0, target_component = 0, source_system = 0;
  uint16_t source_component = 0;
  uint8_t confirmation = 0;  // 0 first transmission, then 1, 2, ...
  bool from_external = true;
};

enum class ClientPhase : uint8_t {
  kIdle,         // the stack is not commanding: nothing streamed
  kNoFcu,        // streaming, but no VehicleStatus within status_timeout_s
  kStreaming,    // heartbeats and setpoints, before the offboard request
  kSwitching,    // DO_SET_MODE offboard outstanding
  kReady,        // offboard, disarmed: the stack asks for no thrust
  kArming,       // ARM outstanding
  kOffboard,     // armed, offboard: the stack flies the vehicle
  kFcuFailsafe,  // PX4 reports a failsafe: it has the vehicle
  kGaveUp,       // a command failed max_attempts times (gave_up_reason())
};
const char* ToString(ClientPhase p);

struct ClientCounters {
  uint64_t stack_commands = 0, stack_commands_rejected = 0;
  uint64_t setpoints = 0, heartbeats = 0;
  uint64_t commands_sent = 0, retries = 0;
  uint64_t acks_accepted = 0, acks_rejected = 0, acks_unexpected = 0;
  uint64_t status_received = 0, status_rejected = 0;
  uint64_t odometry_rejected = 0;
  uint64_t failsafes = 0, gave_up = 0;
};

class OffboardClient {
 public:
  // Options and mapping must be valid (Validate() empty); otherwise the defaults are used.
  OffboardClient(const OffboardClientOptions& options, const ThrustMapping& mapping);

  // The stack's command at now_ns. Returns the setpoint to publish now, or nothing (rejected
  // and counted, or no FCU attitude known yet for the yaw reference).
  std::optional<AttitudeSetpoint> OnStackCommand(int64_t now_ns, const AttitudeThrust& c);
  // PX4's attitude (VehicleOdometry.q, FRD -> NED). A non-finite or non-unit q is rejected.
  void OnOdometry(int64_t now_ns, const Eigen::Quaterniond& q_ned_frd);
  void OnStatus(int64_t now_ns, const StatusInput& s);
  void OnAck(int64_t now_ns, const AckInput& a);

  struct Output {
    bool heartbeat = false;               // publish an OffboardControlMode (attitude = true)
    std::optional<CommandOutput> command;  // publish this VehicleCommand
  };
  // Call at least at heartbeat_rate_hz (a timer); heartbeats are paced here.
  Output Step(int64_t now_ns);

  // The FCU link as the stack's pre-flight checks and operators see it (FcuStatus).
  struct Link {
    bool connected = false;        // a VehicleStatus within status_timeout_s
    bool armed = false, offboard = false, failsafe = false, fcu_preflight_pass = false;
    uint8_t nav_state = 0;         // of the newest VehicleStatus (meaningless unless known)
    bool status_known = false;     // any VehicleStatus received
  };
  Link link(int64_t now_ns) const;

  ClientPhase phase() const { return phase_; }
  bool fcu_failsafe() const { return status_known_ && status_.failsafe; }
  const std::string& gave_up_reason() const { return gave_up_reason_; }
  const ClientCounters& counters() const { return counters_; }
  // One line per transition, failsafe, rejection or give-up since the last call (for the log).
  std::vector<std::string> TakeEvents();

 private:
  struct Pending {
    CommandOutput cmd;
    int attempts = 0;
    int64_t sent_ns = 0;
    enum class Wait { kAck, kConfirm, kRetry } wait = Wait::kAck;
    int64_t since_ns = 0;   // of the current wait
    uint8_t last_result = 0;
  };
  bool StackActive(int64_t now_ns) const;
  bool Confirmed(const CommandOutput& c) const;
  CommandOutput MakeCommand(uint32_t command, float p1, float p2) const;
  std::optional<CommandOutput> Send(int64_t now_ns, const CommandOutput& c);
  std::optional<CommandOutput> Resend(int64_t now_ns);
  void GiveUp(const std::string& reason);
  void SetPhase(ClientPhase p);
  static std::string CommandName(uint32_t command);

  OffboardClientOptions options_;
  ThrustMapping mapping_;
  ClientPhase phase_ = ClientPhase::kIdle;
  ClientCounters counters_;
  std::vector<std::string> events_;
  int64_t last_stack_ns_ = -1;
  double last_thrust_n_ = 0.0;
  int64_t streaming_since_ns_ = -1;
  int64_t next_heartbeat_ns_ = 0;
  int64_t heartbeat_period_ns_ = 0;
  bool odometry_known_ = false;
  double fcu_yaw_enu_ = 0.0;
  int64_t fcu_yaw_ns_ = 0;
  bool status_known_ = false;
  int64_t last_status_ns_ = -1;
  StatusInput status_;
  bool was_failsafe_ = false;
  std::optional<Pending> pending_;
  std::string gave_up_reason_;
};

}  // namespace magpie::px4
