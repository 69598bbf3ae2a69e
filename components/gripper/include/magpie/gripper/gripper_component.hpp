// gripper: the EPM driver logic between the mission and the gripper MCU (or the simulator,
// which plays the MCU).
//
//   in:  rt/<a>/gripper_command (magpie_msgs/GripperCommand, "command") from the mission:
//        ACTION_MAGNETIZE / DEMAGNETIZE / REMAGNETIZE; other actions are rejected and counted
//        rt/<a>/gripper/raw      (magpie_msgs/GripperState, "sensor") from the MCU: magnet
//        state and the four Hall readings [mT], contact = false
//   out: rt/<a>/gripper/pulse   (magpie_msgs/GripperCommand, "command") to the MCU: one pulse
//        per command, at least min_pulse_interval_s apart; a pulse asked too early is delayed
//        (a timer sends it when allowed), not lost
//        rt/<a>/gripper/state   (magpie_msgs/GripperState, "sensor"): the raw sample with
//        `contact` and `hall_contacts` inferred by HallContact (hall_contact.hpp); samples with
//        a NaN reading or an unknown magnet state are rejected, counted, not republished.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>

#include "magpie/gripper/hall_contact.hpp"
#include "magpie/runtime/component.hpp"
#include "magpie_msgs/msg/gripper_command.hpp"
#include "magpie_msgs/msg/gripper_state.hpp"

namespace magpie::gripper {

struct GripperCounters {
  uint64_t commands = 0;           // gripper_command samples received
  uint64_t rejected_commands = 0;  // unknown action
  uint64_t pulses = 0;             // pulses published
  uint64_t delayed_pulses = 0;     // pulses sent later than asked (min interval)
  uint64_t dropped_pulses = 0;     // queue overflow (more than max_queued_pulses waiting)
  uint64_t raw_samples = 0;        // gripper/raw samples received
  uint64_t rejected_samples = 0;   // NaN/inf reading or unknown magnet state
  uint64_t states = 0;             // gripper/state published
};

class GripperComponent : public runtime::Component {
public:
  GripperCounters counters() const;
  const HallContact* hall() const { return hall_ ? &*hall_ : nullptr; }

protected:
  runtime::CallbackReturn OnConfigure() override;
  runtime::CallbackReturn OnCleanup() override;

private:
  void OnCommand(const magpie_msgs::msg::GripperCommand& m);
  void OnRaw(const magpie_msgs::msg::GripperState& m);
  // Sends every due pulse; if one is still waiting, arms a timer for its due time.
  void SendDuePulses();

  std::optional<HallContact> hall_;
  std::optional<PulseQueue> pulses_;
  GripperCounters counters_;
  int64_t last_log_ns_ = INT64_MIN;
  std::shared_ptr<runtime::Publisher<magpie_msgs::msg::GripperCommand>> pulse_pub_;
  std::shared_ptr<runtime::Publisher<magpie_msgs::msg::GripperState>> state_pub_;
  std::shared_ptr<runtime::Subscription<magpie_msgs::msg::GripperCommand>> command_sub_;
  std::shared_ptr<runtime::Subscription<magpie_msgs::msg::GripperState>> raw_sub_;
  std::shared_ptr<runtime::Timer> pulse_timer_;  // armed only while a pulse waits
  magpie_msgs::msg::GripperState state_;         // reused
};

}  // namespace magpie::gripper
