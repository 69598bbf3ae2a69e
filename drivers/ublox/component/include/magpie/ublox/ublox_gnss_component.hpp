// ublox_gnss: a u-blox receiver (ZED-F9P class, UBX protocol 27+) on a serial port.
//
//   out: rt/<a>/gnss/fix (sensor_msgs/NavSatFix, "sensor"), one sample per navigation epoch,
//        frame "<a>/gnss", exactly as the simulator publishes it (docs/hardware.md,
//        "GNSS (u-blox)"); stamp = this container's clock when the epoch's first frame was read
//        (minus receiver_latency_s, 0 by default).
//
// Configure opens the device (raw termios) and, unless configure_receiver is false, sets the
// measurement rate and the NAV-PVT / NAV-HPPOSLLH output of the receiver port with one
// CFG-VALSET and waits for its ACK-ACK (ack_timeout_s per attempt, config_attempts attempts):
// no device, no ACK or an ACK-NAK fails configure with one line naming the device. Activate
// flushes what the kernel buffered and starts the reader thread; it reads, parses, decodes and
// pairs the messages (magpie::ublox::UbxStream) and hands finished epochs to the executor through
// a small lock-protected queue: the component's Waitable, which the reader thread wakes as a DDS
// listener wakes a subscription (inline dispatch when the executor is parked). The executor is
// never blocked on the device. If the device fails (unplugged), the thread closes it, reopens
// and reconfigures it every reopen_interval_s, and logs each change. Deactivate stops the thread
// and logs the counters.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "magpie/runtime/component.hpp"
#include "magpie/runtime/thread_inbox.hpp"
#include "magpie/runtime/executor.hpp"
#include "magpie/ublox/fix.hpp"
#include "magpie/ublox/serial_port.hpp"
#include "magpie/ublox/stream.hpp"
#include "sensor_msgs/msg/nav_sat_fix.hpp"

namespace magpie::ublox {

struct UbloxGnssOptions {
  std::string device = "/dev/ttyACM0";
  int64_t baud_rate = 38400;
  ReceiverPort receiver_port = ReceiverPort::kUart1;
  double rate_hz = 10.0;
  bool high_precision = true;
  bool configure_receiver = true;
  bool disable_nmea = true;
  double ack_timeout_s = 1.0;
  int config_attempts = 3;
  double epoch_timeout_s = 0.0;  // 0 in the parameters: from baud_rate and rate_hz
  double receiver_latency_s = 0.0;
  double reopen_interval_s = 1.0;
  bool publish_no_fix = false;
  MappingOptions mapping;
};

struct UbloxGnssCounters {
  StreamCounters stream;           // parser, decoders, epochs (reader thread)
  uint64_t published = 0;          // NavSatFix samples published
  uint64_t no_fix = 0;             // epochs without a usable fix (published only with publish_no_fix)
  uint64_t rejected_fixes = 0;     // epochs with non-finite / out-of-range values: not published
  uint64_t queue_overflows = 0;    // epochs dropped: the executor fell behind by > queue size
  uint64_t device_errors = 0;      // read/write failures and hang-ups
  uint64_t reconnects = 0;         // device reopened (and reconfigured) after a failure
  uint64_t latency_count = 0;      // arrival of the completing frame -> Publish() returned
  int64_t latency_sum_ns = 0;
  int64_t latency_max_ns = 0;
  uint64_t latency_over_1ms = 0;
};

class UbloxGnssComponent : public runtime::Component {
 public:
  ~UbloxGnssComponent() override;
  UbloxGnssCounters counters() const;  // thread-safe
  const UbloxGnssOptions& options() const { return options_; }

 protected:
  runtime::CallbackReturn OnConfigure() override;
  runtime::CallbackReturn OnActivate() override;
  runtime::CallbackReturn OnDeactivate() override;
  runtime::CallbackReturn OnCleanup() override;

 private:
  // The executor's end of the queue.
  struct Queued {
    GnssFix fix;
  };

  void DeclareParameters();
  // Opens and (if asked) configures the receiver; false with `error` (one line). `wake_fd`
  // (>= 0) readable aborts the wait for the ACK.
  bool OpenDevice(int wake_fd, std::string* error);
  bool ConfigureReceiver(int wake_fd, std::string* error);
  void ReaderLoop();
  void Enqueue(const std::vector<GnssFix>& fixes);
  void WakeExecutor();
  bool PublishOne();  // executor thread (or inline dispatch)
  void StopReader();
  void Unregister();
  std::string CountersLine() const;
  void LogStreamProblems(int64_t now_ns);

  UbloxGnssOptions options_;
  SerialPort port_;
  std::unique_ptr<UbxStream> stream_;  // reader thread (configure thread before it starts)
  std::shared_ptr<runtime::Publisher<sensor_msgs::msg::NavSatFix>> fix_pub_;
  sensor_msgs::msg::NavSatFix message_;  // reused
  std::string frame_id_;

  runtime::ThreadInbox outbox_{[this] { return PublishOne(); }};
  bool registered_ = false;

  std::thread reader_;
  int wake_fd_ = -1;  // eventfd: stops the reader thread
  std::atomic<bool> stop_{false};
  std::atomic<bool> running_{false};  // between activate and deactivate

  mutable std::mutex mutex_;  // queue_ and counters_
  std::deque<Queued> queue_;
  static constexpr size_t kQueueSize = 16;
  UbloxGnssCounters counters_;
  // Reader thread only.
  StreamCounters logged_;  // stream counters at the last problem log line
  int64_t last_problem_log_ns_ = 0;
  // Executor thread only.
  const char* last_mode_ = nullptr;  // last fix mode logged ("RTK fixed", ...)
};

}  // namespace magpie::ublox
