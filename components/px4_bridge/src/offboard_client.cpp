#include "magpie/px4/offboard_client.hpp"

#include <cmath>
#include <sstream>

#include "magpie/px4/frames.hpp"
#include "magpie/px4/px4_defs.hpp"

namespace magpie::px4 {
namespace {

int64_t SToNs(double s) { return static_cast<int64_t>(std::llround(s * 1e9)); }

bool InRange(double v, double lo, double hi) { return v >= lo && v <= hi; }

}  // namespace

const char* ResultName(uint8_t result) {
  switch (result) {
    case kResultAccepted: return "ACCEPTED";
    case kResultTemporarilyRejected: return "TEMPORARILY_REJECTED";
    case kResultDenied: return "DENIED";
    case kResultUnsupported: return "UNSUPPORTED";
    case kResultFailed: return "FAILED";
    case kResultInProgress: return "IN_PROGRESS";
    case kResultCancelled: return "CANCELLED";
  }
  return "UNKNOWN";
}

const char* NavStateName(uint8_t nav_state) {
  switch (nav_state) {
    case kNavStateManual: return "MANUAL";
    case kNavStatePosctl: return "POSCTL";
    case kNavStateAutoLoiter: return "AUTO_LOITER";
    case kNavStateAutoRtl: return "AUTO_RTL";
    case kNavStateDescend: return "DESCEND";
    case kNavStateTermination: return "TERMINATION";
    case kNavStateOffboard: return "OFFBOARD";
    case kNavStateAutoLand: return "AUTO_LAND";
  }
  return "OTHER";
}

const char* ToString(ClientPhase p) {
  switch (p) {
    case ClientPhase::kIdle: return "idle";
    case ClientPhase::kNoFcu: return "no FCU";
    case ClientPhase::kStreaming: return "streaming";
    case ClientPhase::kSwitching: return "switching to offboard";
    case ClientPhase::kReady: return "offboard, disarmed";
    case ClientPhase::kArming: return "arming";
    case ClientPhase::kOffboard: return "offboard, armed";
    case ClientPhase::kFcuFailsafe: return "PX4 failsafe";
    case ClientPhase::kGaveUp: return "gave up";
  }
  return "unknown";
}

std::string OffboardClientOptions::Validate() const {
  std::ostringstream e;
  if (!InRange(heartbeat_rate_hz, 2.0, 100.0)) e << "heartbeat_rate_hz = " << heartbeat_rate_hz << ", expected [2, 100] Hz";
  else if (!(stack_timeout_s > 0.0 && stack_timeout_s <= 5.0)) e << "stack_timeout_s = " << stack_timeout_s << ", expected (0, 5] s";
  else if (!InRange(stream_before_switch_s, 0.0, 10.0)) e << "stream_before_switch_s = " << stream_before_switch_s << ", expected [0, 10] s";
  else if (!(ack_timeout_s > 0.0 && ack_timeout_s <= 10.0)) e << "ack_timeout_s = " << ack_timeout_s << ", expected (0, 10] s";
  else if (!InRange(retry_interval_s, 0.0, 10.0)) e << "retry_interval_s = " << retry_interval_s << ", expected [0, 10] s";
  else if (!(confirm_timeout_s > 0.0 && confirm_timeout_s <= 10.0)) e << "confirm_timeout_s = " << confirm_timeout_s << ", expected (0, 10] s";
  else if (max_attempts < 1 || max_attempts > 100) e << "max_attempts = " << max_attempts << ", expected [1, 100]";
  else if (!(status_timeout_s > 0.0 && status_timeout_s <= 60.0)) e << "status_timeout_s = " << status_timeout_s << ", expected (0, 60] s";
  else if (!InRange(arm_thrust_fraction, 0.0, 2.0)) e << "arm_thrust_fraction = " << arm_thrust_fraction << ", expected [0, 2]";
  return e.str();
}

OffboardClient::OffboardClient(const OffboardClientOptions& options, const ThrustMapping& mapping)
    : options_(options.Validate().empty() ? options : OffboardClientOptions()),
      mapping_(mapping.Validate().empty() ? mapping : ThrustMapping()),
      heartbeat_period_ns_(SToNs(1.0 / options_.heartbeat_rate_hz)) {}

std::vector<std::string> OffboardClient::TakeEvents() {
  std::vector<std::string> e;
  e.swap(events_);
  return e;
}

void OffboardClient::SetPhase(ClientPhase p) {
  if (p == phase_) return;
  events_.push_back(std::string("phase ") + ToString(phase_) + " -> " + ToString(p));
  phase_ = p;
}

bool OffboardClient::StackActive(int64_t now_ns) const {
  return last_stack_ns_ >= 0 && now_ns - last_stack_ns_ <= SToNs(options_.stack_timeout_s);
}

std::optional<AttitudeSetpoint> OffboardClient::OnStackCommand(int64_t now_ns, const AttitudeThrust& c) {
  if (!IsValid(c)) {
    ++counters_.stack_commands_rejected;
    return std::nullopt;
  }
  ++counters_.stack_commands;
  last_stack_ns_ = now_ns;
  last_thrust_n_ = c.thrust_n;
  if (!odometry_known_) return std::nullopt;  // no yaw to build q_d on
  const double yaw_ref = YawReference(fcu_yaw_enu_, 1e-9 * static_cast<double>(now_ns - fcu_yaw_ns_),
                                      c.yaw_rate_radps);
  ++counters_.setpoints;
  return ToAttitudeSetpoint(c, yaw_ref, mapping_);
}

void OffboardClient::OnOdometry(int64_t now_ns, const Eigen::Quaterniond& q) {
  const bool finite = std::isfinite(q.w()) && std::isfinite(q.x()) && std::isfinite(q.y()) && std::isfinite(q.z());
  if (!finite || std::abs(q.norm() - 1.0) > 1e-3) {
    ++counters_.odometry_rejected;
    return;
  }
  fcu_yaw_enu_ = EulerZyxOf(AttitudeNedFrdToEnuFlu(q)).z();
  fcu_yaw_ns_ = now_ns;
  odometry_known_ = true;
}

OffboardClient::Link OffboardClient::link(int64_t now_ns) const {
  Link l;
  l.status_known = status_known_;
  if (!status_known_) return l;
  l.connected = now_ns - last_status_ns_ <= SToNs(options_.status_timeout_s);
  l.armed = status_.arming_state == kArmingStateArmed;
  l.offboard = status_.nav_state == kNavStateOffboard;
  l.failsafe = status_.failsafe;
  l.fcu_preflight_pass = status_.pre_flight_checks_pass;
  l.nav_state = status_.nav_state;
  return l;
}

void OffboardClient::OnStatus(int64_t now_ns, const StatusInput& s) {
  if ((s.arming_state != kArmingStateDisarmed && s.arming_state != kArmingStateArmed) ||
      s.nav_state >= 31 || s.nav_state_user_intention >= 31) {
    ++counters_.status_rejected;
    return;
  }
  ++counters_.status_received;
  if (!status_known_ || s.arming_state != status_.arming_state || s.nav_state != status_.nav_state) {
    std::ostringstream e;
    e << "PX4: " << (s.arming_state == kArmingStateArmed ? "armed" : "disarmed") << ", nav_state "
      << NavStateName(s.nav_state) << " (" << static_cast<int>(s.nav_state) << ")"
      << (s.failsafe ? ", failsafe" : "");
    events_.push_back(e.str());
  }
  if (s.failsafe && !was_failsafe_) {
    ++counters_.failsafes;
    events_.push_back(std::string("PX4 failsafe: nav_state ") + NavStateName(s.nav_state) +
                      ", user intention " + NavStateName(s.nav_state_user_intention));
  } else if (!s.failsafe && was_failsafe_) {
    events_.push_back("PX4 failsafe cleared");
  }
  was_failsafe_ = s.failsafe;
  status_ = s;
  status_known_ = true;
  last_status_ns_ = now_ns;
}

std::string OffboardClient::CommandName(uint32_t command) {
  switch (command) {
    case kCmdDoSetMode: return "offboard mode (DO_SET_MODE)";
    case kCmdComponentArmDisarm: return "arm (COMPONENT_ARM_DISARM)";
  }
  return "command " + std::to_string(command);
}

void OffboardClient::OnAck(int64_t now_ns, const AckInput& a) {
  const bool ours = a.target_system == options_.source_system &&
                    a.target_component == options_.source_component;
  if (!pending_ || a.command != pending_->cmd.command || !ours ||
      pending_->wait != Pending::Wait::kAck) {
    ++counters_.acks_unexpected;
    return;
  }
  if (a.result == kResultInProgress) {
    pending_->since_ns = now_ns;  // still being executed: wait on
    return;
  }
  pending_->last_result = a.result;
  if (a.result == kResultAccepted) {
    ++counters_.acks_accepted;
    pending_->wait = Pending::Wait::kConfirm;
    pending_->since_ns = now_ns;
    return;
  }
  ++counters_.acks_rejected;
  events_.push_back(CommandName(a.command) + ": " + ResultName(a.result) + " (attempt " +
                    std::to_string(pending_->attempts) + ")");
  if (a.result == kResultUnsupported) {
    GiveUp(CommandName(a.command) + ": UNSUPPORTED by the FCU");
    return;
  }
  pending_->wait = Pending::Wait::kRetry;
  pending_->since_ns = now_ns;
}

void OffboardClient::GiveUp(const std::string& reason) {
  gave_up_reason_ = reason;
  ++counters_.gave_up;
  events_.push_back("gave up: " + reason);
  pending_.reset();
  SetPhase(ClientPhase::kGaveUp);
}

bool OffboardClient::Confirmed(const CommandOutput& c) const {
  if (!status_known_) return false;
  if (c.command == kCmdDoSetMode) return status_.nav_state == kNavStateOffboard;
  if (c.command == kCmdComponentArmDisarm) {
    return status_.arming_state == (c.param1 > 0.5f ? kArmingStateArmed : kArmingStateDisarmed);
  }
  return true;
}

CommandOutput OffboardClient::MakeCommand(uint32_t command, float p1, float p2) const {
  CommandOutput c;
  c.command = command;
  c.param1 = p1;
  c.param2 = p2;
  c.target_system = options_.target_system;
  c.target_component = options_.target_component;
  c.source_system = options_.source_system;
  c.source_component = options_.source_component;
  c.from_external = true;
  return c;
}

std::optional<CommandOutput> OffboardClient::Send(int64_t now_ns, const CommandOutput& c) {
  Pending p;
  p.cmd = c;
  p.cmd.confirmation = 0;
  p.attempts = 1;
  p.sent_ns = p.since_ns = now_ns;
  pending_ = p;
  ++counters_.commands_sent;
  return pending_->cmd;
}

std::optional<CommandOutput> OffboardClient::Resend(int64_t now_ns) {
  if (pending_->attempts >= options_.max_attempts) {
    std::ostringstream r;
    r << CommandName(pending_->cmd.command) << ": ";
    switch (pending_->wait) {
      case Pending::Wait::kAck: r << "no ack"; break;
      case Pending::Wait::kRetry: r << ResultName(pending_->last_result); break;
      case Pending::Wait::kConfirm: r << "accepted but VehicleStatus never showed it"; break;
    }
    r << " after " << pending_->attempts << " attempts";
    GiveUp(r.str());
    return std::nullopt;
  }
  ++pending_->attempts;
  pending_->cmd.confirmation = static_cast<uint8_t>(std::min(255, pending_->attempts - 1));
  pending_->wait = Pending::Wait::kAck;
  pending_->sent_ns = pending_->since_ns = now_ns;
  ++counters_.commands_sent;
  ++counters_.retries;
  return pending_->cmd;
}

OffboardClient::Output OffboardClient::Step(int64_t now_ns) {
  Output out;
  if (!StackActive(now_ns)) {
    // The stack stopped: so do heartbeats; PX4 fails safe on its own. A later start is a new
    // attempt (a give-up is forgotten).
    streaming_since_ns_ = -1;
    pending_.reset();
    gave_up_reason_.clear();
    SetPhase(ClientPhase::kIdle);
    return out;
  }
  if (streaming_since_ns_ < 0) {
    streaming_since_ns_ = now_ns;
    next_heartbeat_ns_ = now_ns;
  }
  if (now_ns >= next_heartbeat_ns_) {
    out.heartbeat = true;
    ++counters_.heartbeats;
    next_heartbeat_ns_ += heartbeat_period_ns_;
    if (next_heartbeat_ns_ <= now_ns) next_heartbeat_ns_ = now_ns + heartbeat_period_ns_;  // late: no burst
  }
  if (phase_ == ClientPhase::kGaveUp) return out;
  // An outstanding command first: its ack, its effect, or its retry.
  if (pending_) {
    Pending& p = *pending_;
    const double waited_s = 1e-9 * static_cast<double>(now_ns - p.since_ns);
    switch (p.wait) {
      case Pending::Wait::kAck:
        if (waited_s >= options_.ack_timeout_s) out.command = Resend(now_ns);
        break;
      case Pending::Wait::kRetry:
        if (waited_s >= options_.retry_interval_s) out.command = Resend(now_ns);
        break;
      case Pending::Wait::kConfirm:
        if (Confirmed(p.cmd) || fcu_failsafe()) {
          pending_.reset();
        } else if (waited_s >= options_.confirm_timeout_s) {
          out.command = Resend(now_ns);
        }
        break;
    }
    if (pending_ || phase_ == ClientPhase::kGaveUp) return out;
  }
  const bool status_fresh = status_known_ && now_ns - last_status_ns_ <= SToNs(options_.status_timeout_s);
  if (!status_fresh) {
    SetPhase(ClientPhase::kNoFcu);
    return out;
  }
  if (status_.failsafe) {
    SetPhase(ClientPhase::kFcuFailsafe);
    return out;
  }
  if (status_.nav_state != kNavStateOffboard) {
    const bool streamed = counters_.setpoints > 0 &&
                          now_ns - streaming_since_ns_ >= SToNs(options_.stream_before_switch_s);
    if (!streamed) {
      SetPhase(ClientPhase::kStreaming);
      return out;
    }
    SetPhase(ClientPhase::kSwitching);
    out.command = Send(now_ns, MakeCommand(kCmdDoSetMode, kMavModeFlagCustomModeEnabled,
                                           kPx4MainModeOffboard));
    return out;
  }
  if (status_.arming_state != kArmingStateArmed) {
    const bool wants_thrust = last_thrust_n_ >= options_.arm_thrust_fraction * mapping_.hover_thrust_n &&
                              last_thrust_n_ > 0.0;
    if (!wants_thrust) {
      SetPhase(ClientPhase::kReady);
      return out;
    }
    SetPhase(ClientPhase::kArming);
    out.command = Send(now_ns, MakeCommand(kCmdComponentArmDisarm, 1.0f, 0.0f));
    return out;
  }
  SetPhase(ClientPhase::kOffboard);
  return out;
}

}  // namespace magpie::px4
