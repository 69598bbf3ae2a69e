// Example component: publishes a Heartbeat on rt/<agent>/<topic> at a fixed rate.
#include "magpie/runtime/examples/heartbeat_talker.hpp"

#include "magpie/runtime/msg_convert.hpp"

namespace magpie::runtime::examples {

CallbackReturn HeartbeatTalker::OnConfigure() {
  const double rate_hz = DeclareParameter<double>(
      "rate_hz", 10.0, {"heartbeat publish rate", "Hz", 0.01, 10000.0, {}});
  const std::string topic = DeclareParameter<std::string>(
      "topic", "heartbeat", {"topic name under rt/<agent>/", "", {}, {}, {}});
  const std::string qos = DeclareParameter<std::string>(
      "qos_profile", "command", {"QoS profile", "", {}, {}, {"sensor", "state", "command", "latched"}});
  publisher_ = CreatePublisher<magpie_msgs::msg::Heartbeat>(AgentTopic(topic), qos);
  timer_ = CreateTimer(1.0 / rate_hz, [this] { Tick(); });
  return CallbackReturn::kSuccess;
}

CallbackReturn HeartbeatTalker::OnCleanup() {
  timer_.reset();
  publisher_.reset();
  return CallbackReturn::kSuccess;
}

void HeartbeatTalker::Tick() {
  const int64_t now = NowNs();
  SetStampNs(message_.header().stamp(), now);
  message_.header().frame_id(agent_id());
  message_.source(agent_id() + "/" + name());
  message_.count(++count_);
  publisher_->Publish(message_);
}

}  // namespace magpie::runtime::examples
