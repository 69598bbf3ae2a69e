#pragma once

#include <memory>

#include "magpie/runtime/component.hpp"
#include "magpie_msgs/msg/heartbeat.hpp"

namespace magpie::runtime::examples {

// Parameters: rate_hz (Hz, default 10), topic (default "heartbeat"), qos_profile ("command").
class HeartbeatTalker : public Component {
 public:
  uint64_t count() const { return count_; }

 protected:
  CallbackReturn OnConfigure() override;
  CallbackReturn OnCleanup() override;

 private:
  void Tick();
  std::shared_ptr<Publisher<magpie_msgs::msg::Heartbeat>> publisher_;
  std::shared_ptr<Timer> timer_;
  magpie_msgs::msg::Heartbeat message_;
  uint64_t count_ = 0;
};

}  // namespace magpie::runtime::examples
