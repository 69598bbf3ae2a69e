#pragma once

#include <memory>
#include <vector>

#include "magpie/runtime/component.hpp"
#include "magpie_msgs/msg/heartbeat.hpp"

namespace magpie::runtime::examples {

// Parameters: sources (agent ids, default [own]), topic ("heartbeat"), qos_profile ("command"),
// exit_after (samples, 0 = never), log_every (samples, default 10).
class HeartbeatListener : public Component {
 public:
  uint64_t received() const { return received_; }

 protected:
  CallbackReturn OnConfigure() override;
  CallbackReturn OnCleanup() override;

 private:
  void OnHeartbeat(const magpie_msgs::msg::Heartbeat& m);
  std::vector<std::shared_ptr<Subscription<magpie_msgs::msg::Heartbeat>>> subscriptions_;
  uint64_t received_ = 0;
  int64_t exit_after_ = 0;
  int64_t log_every_ = 10;
};

}  // namespace magpie::runtime::examples
