// mission component: the thin adapter around magpie::mission::MissionLogic (the decentralized
// FSM), with the coverage plan of this agent's region built at configure time.
//
//   in:  rt/<a>/odometry (nav_msgs/Odometry, sensor), rt/<a>/object_tracks (ObjectTracks,
//        sensor), rt/<a>/gripper/state (GripperState, sensor), rt/<a>/battery (BatteryState,
//        sensor), rt/swarm/agent_state (AgentState, state: the other agents' claims),
//        rt/<a>/estimator/status (EstimatorStatus, latched: health relayed in AgentState),
//        rt/<a>/preflight/status (PreflightStatus, latched: with require_preflight, no take-off
//        while it fails; the automatic start waits for it),
//        rt/swarm/mission_command (MissionCommand, mission_command: operators' commands,
//        filtered by CommandFilter, handled by the logic in every state)
//   out: rt/<a>/position_reference (PositionReference, command) each tick,
//        rt/<a>/gripper_command (GripperCommand, command) per requested pulse,
//        rt/swarm/agent_state (AgentState, state) at `agent_state_rate_hz`,
//        rt/<a>/mission_status (MissionStatus, latched) on each transition and at 1 Hz.
// The arena (boundary, optional own region, drop zone) and the static-obstacle map are what a
// team knows before the flight; the objects are found by the camera only.
#pragma once

#include <map>

#include "magpie/common/latest_by_key.hpp"
#include <memory>
#include <string>

#include "magpie/mission/command_filter.hpp"
#include "magpie/mission/mission_logic.hpp"
#include "magpie/planning/obstacle_map.hpp"
#include "magpie/runtime/component.hpp"
#include "magpie_msgs/msg/agent_state.hpp"
#include "magpie_msgs/msg/estimator_status.hpp"
#include "magpie_msgs/msg/gripper_command.hpp"
#include "magpie_msgs/msg/gripper_state.hpp"
#include "magpie_msgs/msg/mission_command.hpp"
#include "magpie_msgs/msg/mission_status.hpp"
#include "magpie_msgs/msg/object_tracks.hpp"
#include "magpie_msgs/msg/position_reference.hpp"
#include "magpie_msgs/msg/preflight_status.hpp"
#include "nav_msgs/msg/odometry.hpp"
#include "sensor_msgs/msg/battery_state.hpp"

namespace magpie::mission {

class MissionComponent : public runtime::Component {
 public:
  const MissionLogic* logic() const { return logic_.get(); }
  const MissionOutput& last_output() const { return last_; }
  const planning::SweepPlan& plan() const { return plan_; }

 protected:
  runtime::CallbackReturn OnConfigure() override;
  runtime::CallbackReturn OnCleanup() override;

 private:
  void Tick();
  void PublishAgentState();
  void PublishStatus(const MissionOutput& out);

  std::unique_ptr<planning::ObstacleMap> map_;
  planning::SweepPlan plan_;
  std::unique_ptr<MissionLogic> logic_;
  MissionInputs in_;
  MissionOutput last_;
  int64_t logged_transitions_ = 0;  // MissionStatus.transitions_total already logged
  uint64_t logged_discredited_ = 0;  // MissionStatus.claims_discredited already logged
  // The latest state per peer, at most 64 peers (a flood of made-up agent ids cannot grow it).
  common::LatestByKey<PeerState> peers_{64};
  std::unique_ptr<CommandFilter> command_filter_;
  std::vector<OperatorCommand> pending_commands_;  // accepted since the last tick, in order
  int64_t start_ns_ = 0;
  bool started_ = false;
  std::string auto_start_blocker_;  // why the automatic start waits (logged when it changes)
  bool auto_start_ = true;
  int32_t priority_ = 0;
  int agent_index_ = -1;  // team index (AgentState.team_index)
  int64_t agent_state_period_ns_ = 0, next_agent_state_ns_ = 0;
  int64_t next_status_ns_ = 0;
  uint64_t tracks_rejected_ = 0;
  // Relayed in AgentState: the estimator's own health (EstimatorStatus; not-initialised until
  // the first status), the odometry's 1-sigma horizontal position, the battery's percentage.
  uint8_t estimator_health_ = 0;
  uint64_t estimator_status_rejected_ = 0;  // health code out of range
  double position_stddev_m_ = 0.0;
  float battery_percentage_ = 0.0f;
  std::shared_ptr<runtime::Publisher<magpie_msgs::msg::PositionReference>> reference_pub_;
  std::shared_ptr<runtime::Publisher<magpie_msgs::msg::GripperCommand>> gripper_pub_;
  std::shared_ptr<runtime::Publisher<magpie_msgs::msg::AgentState>> agent_state_pub_;
  std::shared_ptr<runtime::Publisher<magpie_msgs::msg::MissionStatus>> status_pub_;
  std::shared_ptr<runtime::Subscription<nav_msgs::msg::Odometry>> odometry_sub_;
  std::shared_ptr<runtime::Subscription<magpie_msgs::msg::ObjectTracks>> tracks_sub_;
  std::shared_ptr<runtime::Subscription<magpie_msgs::msg::GripperState>> gripper_sub_;
  std::shared_ptr<runtime::Subscription<sensor_msgs::msg::BatteryState>> battery_sub_;
  std::shared_ptr<runtime::Subscription<magpie_msgs::msg::PreflightStatus>> preflight_sub_;
  std::shared_ptr<runtime::Subscription<magpie_msgs::msg::AgentState>> agents_sub_;
  std::shared_ptr<runtime::Subscription<magpie_msgs::msg::EstimatorStatus>> estimator_status_sub_;
  std::shared_ptr<runtime::Subscription<magpie_msgs::msg::MissionCommand>> command_sub_;
  std::shared_ptr<runtime::Timer> timer_;
};

}  // namespace magpie::mission
