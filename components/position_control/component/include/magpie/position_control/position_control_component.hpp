// position_control component: the thin adapter around magpie::control::PositionController.
//
//   in:  rt/<a>/odometry (nav_msgs/Odometry, sensor; twist in base_link, rotated into W here)
//        rt/<a>/position_reference (magpie_msgs/PositionReference, command)
//        rt/swarm/agent_state (magpie_msgs/AgentState, state; every other agent, keyed)
//   out: rt/<a>/attitude_thrust_command (magpie_msgs/AttitudeThrustCommand, command) at
//        `rate_hz`, always (idle: zero thrust; fallbacks as the library decides).
// Motors off after landing: when no reference came for `reference_timeout_s` and the last one
// was at or below `idle_altitude_m` (the mission's landing reference), the command is level with
// thrust ramped to zero over `motor_ramp_s`: the vehicle rests on the ground instead of the NMPC holding a point in the
// ground. A stale reference in the air is held (hover), as the library does.
// Parameters: options_file (bringup/config/position_control.yaml format), priority (right of
// way), rate_hz, min_distance_m. The agent's numeric id for tie-breaks is a stable hash of its
// agent id (FNV-1a), the same on every agent.
#pragma once

#include "magpie/common/latest_by_key.hpp"

#include <map>
#include <memory>
#include <string>

#include "magpie/position_control/landing.hpp"
#include "magpie/position_control/position_controller.hpp"
#include "magpie/runtime/component.hpp"
#include "magpie_msgs/msg/agent_state.hpp"
#include "magpie_msgs/msg/attitude_thrust_command.hpp"
#include "magpie_msgs/msg/position_reference.hpp"
#include "nav_msgs/msg/odometry.hpp"

namespace magpie::control {

// Stable 32-bit id of an agent name (FNV-1a), used for deterministic tie-breaks.
uint32_t AgentNumericId(const std::string& agent_id);

class PositionControlComponent : public runtime::Component {
 public:
  const PositionController* controller() const { return controller_.get(); }
  const ControllerStatus& last_status() const { return last_status_; }

 protected:
  runtime::CallbackReturn OnConfigure() override;
  runtime::CallbackReturn OnCleanup() override;

 private:
  void OnOdometry(const nav_msgs::msg::Odometry& m);
  void OnReference(const magpie_msgs::msg::PositionReference& m);
  void OnAgentState(const magpie_msgs::msg::AgentState& m);
  void Tick();

  std::unique_ptr<PositionController> controller_;
  // The latest state per other agent, at most 64 (a flood of made-up agent ids cannot grow it).
  common::LatestByKey<AgentObstacle> agents_{64};
  std::shared_ptr<runtime::Publisher<magpie_msgs::msg::AttitudeThrustCommand>> command_pub_;
  std::shared_ptr<runtime::Subscription<nav_msgs::msg::Odometry>> odometry_sub_;
  std::shared_ptr<runtime::Subscription<magpie_msgs::msg::PositionReference>> reference_sub_;
  std::shared_ptr<runtime::Subscription<magpie_msgs::msg::AgentState>> agents_sub_;
  std::shared_ptr<runtime::Timer> timer_;
  ControllerStatus last_status_;
  int64_t last_reference_ns_ = -1;
  double last_reference_z_ = 0.0;
  std::unique_ptr<LandingLogic> landing_;  // motors off after touchdown (landing.hpp)
  ControlMode last_mode_ = ControlMode::kIdle;
};

}  // namespace magpie::control
