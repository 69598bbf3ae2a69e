// The host's side of the gripper MCU link (docs/hardware.md, "Gripper MCU protocol"): handshake,
// pulse delivery and the MCU's clock. A plain class driven by the caller with the host time of
// each step (no threads, no I/O, no clock of its own), so a test steps it with a fake clock:
//
//   link.Start(now)                           HELLO; then CONFIG(state_rate_hz); then ready
//   link.OnBytes(data, n, now)                bytes read from the device
//   link.RequestPulse(Direction::kOn, now)    queued, sent when allowed
//   link.Tick(now)                            timeouts and held pulses; call at NextDeadlineNs()
//   link.TakeOutput(&bytes)                   what to write to the device
//   link.TakeStates(&states), TakeEvents(&events)
//
// Pulses: one in flight at a time, in the order asked, each with its own sequence number, resent
// every ack_timeout until its PULSE_ACK arrives (the MCU answers a repeated sequence number with
// the same answer without firing again, so a lost ACK costs a resend, not a second pulse). A
// pulse is sent no earlier than min_pulse_interval after the previous pulse's "done" ACK was
// received (the MCU fired it before it answered, so the MCU sees at least that interval too); a
// request that comes sooner is held and sent when allowed. "Too soon" / "busy" answers hold the
// pulse and resend it later. After max_retries unanswered resends, or no frame at all for
// link_timeout, the link is lost: HELLO again, and the pulse in flight is resent once the MCU
// answers. The same after a BOOT (the MCU reset): its memory of sequence numbers is gone, so a
// pulse whose ACK was lost across the reset is resent and may fire twice (harmless for an EPM:
// the same direction again). Delayed, not lost: a pulse is only given up after pulse_expiry
// (counted, reported) or if the MCU rejects it as invalid; beyond max_queued_pulses waiting, the
// oldest waiting one is dropped (counted, reported).
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <limits>
#include <string>
#include <vector>

#include "magpie/gripper_mcu/protocol.hpp"

namespace magpie::gripper_mcu {

constexpr int64_t kNever = std::numeric_limits<int64_t>::max();

// MCU microseconds (uint32, wrapping every 71.6 min) -> host nanoseconds.
//
// Unwrapping picks the 64-bit MCU time congruent to the reading that is closest to what the host
// clock predicts since the previous reading (so even a silence longer than half the wrap period
// unwraps right). The offset host - MCU is the minimum of (arrival time - MCU time) over the last
// `window` of readings: a frame is never received before it was sent, so the least delayed
// reading bounds the offset best, and the window lets the estimate follow a drifting MCU
// oscillator. Stamps never lie in the future of their arrival and never go backwards. An MCU
// time behind the previous one, or ahead of the host's prediction by more than 1 s + 2 % of the
// time since the previous reading (frames arrive late, never early), means the MCU's clock
// restarted (a reset whose BOOT was lost): the mapping restarts (counted in jumps).
class McuClock {
public:
  explicit McuClock(int64_t window_ns = 2'000'000'000) : window_ns_(window_ns) {}
  // The host time of MCU instant `mcu_time_us`, read from a frame that arrived at host `rx_ns`.
  int64_t Map(uint32_t mcu_time_us, int64_t rx_ns);
  // Forget the MCU's time base (after its reset).
  void Reset();

  bool synced() const { return have_; }
  int64_t offset_ns() const { return window_.empty() ? 0 : window_.front().offset_ns; }
  int64_t unwrapped_us() const { return unwrapped_us_; }
  uint64_t wraps() const { return wraps_; }
  uint64_t jumps() const { return jumps_; }

private:
  struct Sample {
    int64_t rx_ns;
    int64_t offset_ns;
  };
  int64_t window_ns_;
  bool have_ = false;
  int64_t unwrapped_us_ = 0;
  int64_t last_rx_ns_ = 0;
  int64_t last_stamp_ns_ = 0;
  uint64_t wraps_ = 0;
  uint64_t jumps_ = 0;
  std::deque<Sample> window_;  // offsets increasing from front to back (a sliding minimum)
};

struct LinkOptions {
  int64_t min_pulse_interval_ns = 200'000'000;  // host spacing of pulses (>= the MCU's)
  uint16_t pulse_duration_ms = 20;              // coil pulse length, [1, 1000]
  int64_t ack_timeout_ns = 50'000'000;          // resend HELLO / CONFIG / PULSE after this
  int max_retries = 10;                         // resends before the link counts as lost
  int64_t busy_retry_ns = 50'000'000;           // resend after a "busy" answer
  int64_t link_timeout_ns = 500'000'000;        // no frame for this long: link lost
  int64_t pulse_expiry_ns = 2'000'000'000;      // a pulse not acknowledged by then is given up
  size_t max_queued_pulses = 8;                 // waiting pulses (the one in flight included)
  uint16_t state_rate_hz = 50;                  // asked of the MCU with CONFIG, [1, 1000]
  int64_t clock_window_ns = 2'000'000'000;      // McuClock window
  uint16_t first_seq = 1;                       // first pulse sequence number

  // Empty if consistent, else "<field>: expected ..., got ...".
  std::string Validate() const;
};

enum class LinkState {
  kIdle,          // not started
  kHello,         // HELLO sent, waiting for HELLO_ACK (resent every ack_timeout)
  kConfig,        // CONFIG sent, waiting for CONFIG_ACK
  kReady,         // pulses flow, STATE is mapped
  kIncompatible,  // other protocol version, or the STATE rate rejected: silent until a BOOT
};
const char* ToString(LinkState s);

// One STATE, on the host clock.
struct StateSample {
  int64_t stamp_ns = 0;     // the MCU's time of the reading, mapped to the host clock
  int64_t rx_ns = 0;        // host time the frame's bytes were read
  int64_t mcu_time_us = 0;  // unwrapped MCU time
  MagnetState magnet = MagnetState::kOff;
  std::array<float, 4> hall_mT{};
  uint32_t pulse_count = 0;
};

struct LinkEvent {
  enum class Kind {
    kReady,          // handshake complete (version, firmware_id)
    kIncompatible,   // detail says why (version or rate)
    kMcuReset,       // a BOOT (cause, firmware_id)
    kLinkLost,       // detail says why; HELLO follows
    kTimeJump,       // the MCU's time went backwards without a BOOT
    kPulseDone,      // seq, direction, attempts (transmissions), latency_ns (asked -> ACK)
    kPulseRejected,  // seq, result (too soon / busy): held, resent later
    kPulseFailed,    // seq, detail: expired or rejected as invalid
    kPulseDropped,   // seq: the oldest waiting pulse, queue full
  };
  Kind kind = Kind::kReady;
  int64_t t_ns = 0;
  uint16_t seq = 0;
  Direction direction = Direction::kOff;
  PulseResult result = PulseResult::kDone;
  int attempts = 0;
  int64_t latency_ns = 0;
  uint8_t version = 0;
  uint32_t firmware_id = 0;
  ResetCause cause = ResetCause::kUnknown;
  std::string detail;
};
const char* ToString(LinkEvent::Kind k);
std::string Describe(const LinkEvent& e);

struct LinkCounters {
  uint64_t pulses_requested = 0;
  uint64_t pulses_sent = 0;      // first transmissions
  uint64_t retransmissions = 0;  // every further transmission of a pulse
  uint64_t pulses_done = 0;
  uint64_t held = 0;  // requests not sent at once (interval, queue, link)
  uint64_t rejected_too_soon = 0;
  uint64_t rejected_busy = 0;
  uint64_t rejected_invalid = 0;
  uint64_t expired = 0;
  uint64_t dropped = 0;         // queue overflow
  uint64_t duplicate_acks = 0;  // PULSE_ACKs for no pulse in flight (repeats, stale)
  uint64_t hellos_sent = 0;
  uint64_t configs_sent = 0;
  uint64_t handshakes = 0;  // times the link became ready
  uint64_t mcu_resets = 0;  // BOOTs (repeats before the next HELLO_ACK not counted)
  uint64_t link_losses = 0;
  uint64_t time_jumps = 0;
  uint64_t states = 0;
  uint64_t ignored_frames = 0;  // good frames not expected now (host-bound types: an echo?)
};

class GripperLink {
public:
  explicit GripperLink(LinkOptions options = {});

  void Start(int64_t now_ns);
  void OnBytes(const uint8_t* data, size_t size, int64_t now_ns);
  // A message already decoded (tests; OnBytes calls it per frame).
  void OnMessage(const Message& m, int64_t now_ns);
  // Queues a pulse; returns its sequence number.
  uint16_t RequestPulse(Direction direction, int64_t now_ns);
  void Tick(int64_t now_ns);
  // The device was reopened: the partial frame is dropped, the handshake starts again (queued
  // pulses kept).
  void Restart(int64_t now_ns, const std::string& reason);
  // When Tick() must run next (kNever: nothing pending).
  int64_t NextDeadlineNs() const;

  // Appends what to write to the device and clears it.
  void TakeOutput(std::vector<uint8_t>* out);
  void TakeStates(std::vector<StateSample>* out);
  void TakeEvents(std::vector<LinkEvent>* out);
  bool has_output() const { return !out_.empty(); }

  LinkState state() const { return state_; }
  bool ready() const { return state_ == LinkState::kReady; }
  uint8_t mcu_version() const { return mcu_version_; }
  uint32_t firmware_id() const { return firmware_id_; }
  size_t queued_pulses() const { return queue_.size(); }
  int64_t next_pulse_allowed_ns() const { return next_allowed_ns_; }
  const LinkOptions& options() const { return options_; }
  const LinkCounters& counters() const { return counters_; }
  const ParserCounters& parser() const { return parser_.counters(); }
  const McuClock& mcu_clock() const { return clock_; }

private:
  struct Pending {
    uint16_t seq = 0;
    Direction direction = Direction::kOff;
    int64_t asked_ns = 0;
    int64_t deadline_ns = 0;    // in flight: resend then
    int64_t not_before_ns = 0;  // held after a rejection
    int attempts = 0;           // transmissions since the last answer / reconnection
    int transmissions = 0;      // all transmissions
    bool in_flight = false;
  };
  void Handle(const Message& m, int64_t now);
  void HandlePulseAck(const PulseAck& a, int64_t now);
  void Service(int64_t now);
  void LinkLost(int64_t now, const std::string& reason);
  void BackToHello(int64_t now);
  void ExpirePulses(int64_t now);
  void Transmit(Pending& p, int64_t now);
  void Send(const Message& m) { AppendFrame(m, &out_); }
  void Emit(LinkEvent e) { events_.push_back(std::move(e)); }
  LinkEvent PulseEvent(LinkEvent::Kind kind, const Pending& p, int64_t now) const;

  LinkOptions options_;
  Parser parser_;
  McuClock clock_;
  LinkState state_ = LinkState::kIdle;
  int64_t next_send_ns_ = 0;  // HELLO / CONFIG (re)send time
  int attempts_ = 0;          // CONFIG transmissions
  int64_t last_rx_ns_ = 0;
  int64_t next_allowed_ns_ = std::numeric_limits<int64_t>::min();
  bool boot_since_ack_ = false;
  uint8_t mcu_version_ = 0;
  uint32_t firmware_id_ = 0;
  uint16_t next_seq_;
  std::deque<Pending> queue_;
  std::vector<uint8_t> out_;
  std::vector<StateSample> states_;
  std::vector<LinkEvent> events_;
  LinkCounters counters_;
};

}  // namespace magpie::gripper_mcu
