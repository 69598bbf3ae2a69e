// gripper_mcu: the driver of the gripper's MCU over a serial port (docs/hardware.md, "Gripper
// MCU"), in the simulator's place behind the same topics:
//
//   in:  rt/<a>/gripper/pulse (magpie_msgs/GripperCommand, "command") from the gripper
//        component: ACTION_MAGNETIZE / ACTION_REMAGNETIZE -> an "on" pulse, ACTION_DEMAGNETIZE
//        -> an "off" pulse; other actions rejected and counted. Delayed, not lost (link.hpp).
//   out: rt/<a>/gripper/raw (magpie_msgs/GripperState, "sensor"), one per MCU STATE: magnet
//        state, the four Hall readings [mT], contact false, hall_contacts 0, frame_id
//        "<a>/gripper", stamped with the MCU's time of the reading mapped to the container clock.
//
// Threads: the device belongs to the component's own I/O thread, which runs the link logic
// (GripperLink) and waits in ppoll() on the device and an eventfd; the executor never blocks on
// the device. Pulse requests go to the I/O thread through a lock-protected queue and the
// eventfd; states and link events come back through another queue, announced to the executor
// the way a DDS listener announces a sample (a Waitable marked ready, or run at once when the
// executor is parked: Executor::TryDispatchInline), so they are published on the executor's
// terms within microseconds, not at the next tick of a polling timer.
//
// Configure opens the device and waits up to hello_timeout_s for the MCU's HELLO_ACK and
// CONFIG_ACK: a device that cannot be opened, an MCU that does not answer, or one speaking
// another protocol version fails configure with one line naming the device. After that, a lost
// device (unplugged USB adapter) is reopened every reopen_interval_s and the handshake redone.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "magpie/gripper_mcu/link.hpp"
#include "magpie/runtime/component.hpp"
#include "magpie/runtime/thread_inbox.hpp"
#include "magpie_msgs/msg/gripper_command.hpp"
#include "magpie_msgs/msg/gripper_state.hpp"

namespace magpie::gripper_mcu {

struct GripperMcuCounters {
  uint64_t commands = 0;           // gripper/pulse samples received
  uint64_t rejected_commands = 0;  // unknown action
  uint64_t states_published = 0;
  uint64_t states_dropped = 0;   // arrived while not active, or the publish failed
  uint64_t latency_samples = 0;  // arrival (read()) -> publish, per published state
  int64_t latency_sum_ns = 0;
  int64_t latency_max_ns = 0;
  uint64_t bytes_in = 0;
  uint64_t bytes_out = 0;
  uint64_t device_errors = 0;  // read/write failures, hang-ups
  uint64_t reopens = 0;
  LinkCounters link;
  ParserCounters parser;
};

class GripperMcuComponent : public runtime::Component {
public:
  GripperMcuComponent();
  ~GripperMcuComponent() override;
  // Thread-safe snapshot.
  GripperMcuCounters counters() const;
  LinkState link_state() const;
  const std::string& device() const { return device_; }

protected:
  runtime::CallbackReturn OnConfigure() override;
  runtime::CallbackReturn OnActivate() override;
  runtime::CallbackReturn OnDeactivate() override;
  runtime::CallbackReturn OnCleanup() override;

private:
  void OnPulse(const magpie_msgs::msg::GripperCommand& m);
  void IoLoop();
  void Announce();  // I/O thread: something is in the outbox
  bool Drain();     // executor thread: publish states, log events
  void Log(const LinkEvent& e);
  void TearDown();  // stop the I/O thread, close everything
  std::string NoAnswerText() const;

  // Parameters.
  std::string device_;
  long baud_ = 115200;
  LinkOptions options_;
  int64_t hello_timeout_ns_ = 0;
  int64_t reopen_interval_ns_ = 0;

  runtime::Executor* executor_ = nullptr;
  std::unique_ptr<runtime::ThreadInbox> inbox_;
  bool inbox_added_ = false;
  std::shared_ptr<runtime::Publisher<magpie_msgs::msg::GripperState>> raw_pub_;
  std::shared_ptr<runtime::Subscription<magpie_msgs::msg::GripperCommand>> pulse_sub_;
  magpie_msgs::msg::GripperState msg_;  // reused

  // The I/O thread's (only it touches them while it runs).
  int fd_ = -1;
  int event_fd_ = -1;
  std::optional<GripperLink> link_;
  std::thread io_;

  // Shared, under mutex_.
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::vector<Direction> requests_;      // executor -> I/O thread
  std::vector<StateSample> out_states_;  // I/O thread -> executor
  std::vector<LinkEvent> out_events_;
  LinkState link_state_ = LinkState::kIdle;
  GripperMcuCounters counters_;
  std::string last_device_error_;

  // The executor's, swapped with the shared ones.
  std::vector<StateSample> states_;
  std::vector<LinkEvent> events_;
};

}  // namespace magpie::gripper_mcu
