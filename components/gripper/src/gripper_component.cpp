#include "magpie/gripper/gripper_component.hpp"

#include "magpie/runtime/msg_convert.hpp"

#include <algorithm>

namespace magpie::gripper {
namespace {

using runtime::CallbackReturn;
namespace cmd = magpie_msgs::msg::GripperCommand_Constants;

}  // namespace

GripperCounters GripperComponent::counters() const {
  GripperCounters c = counters_;
  if (pulses_) {
    c.delayed_pulses = pulses_->delayed();
    c.dropped_pulses = pulses_->dropped();
  }
  return c;
}

CallbackReturn GripperComponent::OnConfigure() {
  const double min_interval_s = DeclareParameter<double>(
      "min_pulse_interval_s", 0.2,
      {"minimum time between two EPM pulses (the MCU's recharge time)", "s", 0.0, 10.0, {}});
  const int max_queued =
      DeclareParameter<int>("max_queued_pulses", 8,
                            {"pulses that may wait for the interval; beyond, the oldest waiting "
                             "one is dropped and counted",
                             "",
                             1,
                             64,
                             {}});
  HallContactOptions o;
  o.baseline_off_mT = DeclareParameter<double>(
      "hall_baseline_off_mT", o.baseline_off_mT,
      {"Hall reading with the magnet off and no object", "mT", -1000.0, 1000.0, {}});
  o.baseline_on_mT = DeclareParameter<double>(
      "hall_baseline_on_mT", o.baseline_on_mT,
      {"Hall reading with the magnet on and no object", "mT", -1000.0, 1000.0, {}});
  o.change_off_mT = DeclareParameter<double>(
      "hall_change_off_mT", o.change_off_mT,
      {"reading change with a ferrous disc in contact, magnet off (non-zero)",
       "mT",
       -1000.0,
       1000.0,
       {}});
  o.change_on_mT = DeclareParameter<double>(
      "hall_change_on_mT", o.change_on_mT,
      {"reading change with a ferrous disc in contact, magnet on (non-zero)",
       "mT",
       -1000.0,
       1000.0,
       {}});
  o.min_contact_sensors = DeclareParameter<int>(
      "min_contact_sensors", o.min_contact_sensors,
      {"Hall sensors (of 4) indicating contact needed for contact = true", "", 1, 4, {}});
  if (std::string e = o.Validate(); !e.empty()) {
    // Name the parameter: every option but min_contact_sensors is hall_<field>.
    throw runtime::ParameterError(e.rfind("min_contact_sensors", 0) == 0 ? e : "hall_" + e);
  }
  hall_.emplace(o);
  pulses_.emplace(runtime::SToNs(min_interval_s), max_queued);
  counters_ = GripperCounters();

  pulse_pub_ =
      CreatePublisher<magpie_msgs::msg::GripperCommand>(AgentTopic("gripper/pulse"), "command");
  state_pub_ =
      CreatePublisher<magpie_msgs::msg::GripperState>(AgentTopic("gripper/state"), "sensor");
  command_sub_ = CreateSubscription<magpie_msgs::msg::GripperCommand>(
      AgentTopic("gripper_command"), "command",
      [this](const magpie_msgs::msg::GripperCommand& m) { OnCommand(m); });
  raw_sub_ = CreateSubscription<magpie_msgs::msg::GripperState>(
      AgentTopic("gripper/raw"), "sensor",
      [this](const magpie_msgs::msg::GripperState& m) { OnRaw(m); });
  return CallbackReturn::kSuccess;
}

CallbackReturn GripperComponent::OnCleanup() {
  pulse_timer_.reset();
  raw_sub_.reset();
  command_sub_.reset();
  state_pub_.reset();
  pulse_pub_.reset();
  pulses_.reset();
  hall_.reset();
  return CallbackReturn::kSuccess;
}

void GripperComponent::OnCommand(const magpie_msgs::msg::GripperCommand& m) {
  ++counters_.commands;
  const uint8_t a = m.action();
  if (a != cmd::ACTION_MAGNETIZE && a != cmd::ACTION_DEMAGNETIZE && a != cmd::ACTION_REMAGNETIZE) {
    ++counters_.rejected_commands;
    log().Warn() << "gripper_command rejected: action " << static_cast<int>(a)
                 << ", expected 1 (magnetize), 2 (demagnetize) or 3 (remagnetize)";
    return;
  }
  pulses_->Push(a, NowNs());
  SendDuePulses();
}

void GripperComponent::SendDuePulses() {
  const int64_t now = NowNs();
  uint8_t action = 0;
  while (pulses_->PopDue(now, &action)) {
    magpie_msgs::msg::GripperCommand pulse;
    runtime::SetStampNs(pulse.header().stamp(), now);
    pulse.header().frame_id(agent_id() + "/gripper");
    pulse.action(action);
    if (pulse_pub_->Publish(pulse)) ++counters_.pulses;
  }
  if (pulses_->empty() || pulse_timer_) return;
  // One timer per wait, destroyed when it fired: the runtime has no one-shot timer.
  const int64_t wait_ns = std::max<int64_t>(pulses_->NextDueNs() - now, 1);
  pulse_timer_ = CreateTimer(runtime::NsToS(wait_ns), [this] {
    pulse_timer_->Destroy();
    pulse_timer_.reset();
    SendDuePulses();
  });
}

void GripperComponent::OnRaw(const magpie_msgs::msg::GripperState& m) {
  ++counters_.raw_samples;
  HallDecision d;
  if (!hall_->Update(m.magnet(), m.hall(), &d)) {
    ++counters_.rejected_samples;
    const int64_t now = NowNs();
    if (last_log_ns_ == INT64_MIN || now - last_log_ns_ >= runtime::kNsPerS) {
      last_log_ns_ = now;
      log().Warn() << "gripper/raw sample rejected (NaN/inf reading or magnet state "
                   << static_cast<int>(m.magnet()) << "), " << counters_.rejected_samples
                   << " so far";
    }
    return;
  }
  state_ = m;
  state_.contact(d.contact);
  state_.hall_contacts(static_cast<uint8_t>(d.hall_contacts));
  if (state_pub_->Publish(state_)) ++counters_.states;
}

}  // namespace magpie::gripper
