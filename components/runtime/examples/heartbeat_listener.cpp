// Example component: subscribes to the heartbeats of the agents in `sources` and logs them.
#include "magpie/runtime/examples/heartbeat_listener.hpp"

namespace magpie::runtime::examples {

CallbackReturn HeartbeatListener::OnConfigure() {
  const auto sources = DeclareParameter<std::vector<std::string>>(
      "sources", {agent_id()}, {"agents whose rt/<agent>/<topic> to follow", "", {}, {}, {}});
  const std::string topic = DeclareParameter<std::string>(
      "topic", "heartbeat", {"topic name under rt/<source>/", "", {}, {}, {}});
  const std::string qos = DeclareParameter<std::string>(
      "qos_profile", "command", {"QoS profile", "", {}, {}, {"sensor", "state", "command", "latched"}});
  exit_after_ = DeclareParameter<int64_t>(
      "exit_after", 0, {"stop the container after this many samples (0: never)", "", 0.0, {}, {}});
  log_every_ = DeclareParameter<int64_t>(
      "log_every", 10, {"log one line per this many samples", "", 1.0, {}, {}});
  for (const auto& source : sources) {
    subscriptions_.push_back(CreateSubscription<magpie_msgs::msg::Heartbeat>(
        "rt/" + source + "/" + topic, qos,
        [this](const magpie_msgs::msg::Heartbeat& m) { OnHeartbeat(m); }));
  }
  return CallbackReturn::kSuccess;
}

CallbackReturn HeartbeatListener::OnCleanup() {
  subscriptions_.clear();
  return CallbackReturn::kSuccess;
}

void HeartbeatListener::OnHeartbeat(const magpie_msgs::msg::Heartbeat& m) {
  ++received_;
  if (received_ % static_cast<uint64_t>(log_every_) == 0 || received_ == 1) {
    log().Info() << "heartbeat #" << m.count() << " from " << m.source() << " (" << received_
                 << " received)";
  }
  if (exit_after_ > 0 && received_ >= static_cast<uint64_t>(exit_after_)) {
    log().Info() << "received " << received_ << " heartbeats, stopping";
    RequestShutdown();
  }
}

}  // namespace magpie::runtime::examples
