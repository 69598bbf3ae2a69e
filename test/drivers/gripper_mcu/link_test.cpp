// The host's link logic (GripperLink, McuClock) against the emulated firmware (McuFirmware) on a
// fake clock: no threads, no sleeps, every run the same. A Bench carries frames between the two
// with a latency, and loses, duplicates or corrupts the ones a test chooses.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "magpie/gripper_mcu/link.hpp"
#include "magpie/gripper_mcu/protocol.hpp"
#include "mcu_firmware.hpp"

namespace magpie::gripper_mcu {
namespace {

using testing::FiredPulse;
using testing::FirmwareOptions;
using testing::McuFirmware;
using Bytes = std::vector<uint8_t>;

constexpr int64_t kMs = 1'000'000;
constexpr int64_t kS = 1'000'000'000;

template <class T>
bool Is(const Message& m) {
  return std::holds_alternative<T>(m);
}

// Link and firmware joined by two one-way channels on a fake clock [ns].
class Bench {
public:
  explicit Bench(LinkOptions lo = {}, FirmwareOptions fo = {}) : link(lo), mcu(fo) {}

  GripperLink link;
  McuFirmware mcu;
  int64_t now = 10 * kS;
  int64_t latency_ns = 1 * kMs;  // each way, per frame
  int64_t jitter_ns = 0;         // extra, uniform in [0, jitter]
  double loss_to_host = 0, loss_to_mcu = 0, dup_to_host = 0, dup_to_mcu = 0;
  double corrupt_to_host = 0, corrupt_to_mcu = 0;
  // Per-frame decisions after the random ones: 0 drop, 1 pass, 2 duplicate.
  std::function<int(const Message&)> to_host;
  std::function<int(const Message&)> to_mcu;
  // Frames dropped by the channels (random or chosen), per direction.
  int dropped_to_host = 0;
  int dropped_to_mcu = 0;

  std::vector<StateSample> states;
  std::vector<LinkEvent> events;
  struct Sent {
    int64_t t_ns;  // when the MCU sent it (its readings' true host time)
    State state;
  };
  std::vector<Sent> states_sent;

  void Start() {
    mcu.PowerOn(now / 1000, ResetCause::kPowerOn);
    link.Start(now);
    Pump();
  }
  // Runs until `t`.
  void RunUntil(int64_t t) {
    while (now < t) Step(t);
  }
  // Runs until pred() or `t`; returns pred().
  bool RunUntil(const std::function<bool()>& pred, int64_t t) {
    while (!pred() && now < t) Step(t);
    return pred();
  }
  int Count(LinkEvent::Kind kind) const {
    return static_cast<int>(std::count_if(events.begin(), events.end(),
                                          [&](const LinkEvent& e) { return e.kind == kind; }));
  }
  const LinkEvent* Last(LinkEvent::Kind kind) const {
    for (auto it = events.rbegin(); it != events.rend(); ++it) {
      if (it->kind == kind) return &*it;
    }
    return nullptr;
  }
  bool Ready() const { return link.ready(); }

private:
  struct InTransit {
    int64_t at;
    Bytes bytes;
  };
  int Decide(const Message& m, double loss, double dup,
             const std::function<int(const Message&)>& f) {
    int copies = 1;
    if (loss > 0 && U() < loss) copies = 0;
    if (copies && dup > 0 && U() < dup) copies = 2;
    if (copies && f) {
      const int chosen = f(m);
      copies = chosen == 0 ? 0 : std::max(copies, chosen);
    }
    return copies;
  }
  double U() { return std::uniform_real_distribution<double>(0, 1)(rng_); }
  void Corrupt(Bytes* b, double p) {
    if (p > 0 && U() < p && b->size() > 1) {
      (*b)[std::uniform_int_distribution<size_t>(0, b->size() - 2)(rng_)] ^= 0x10;
    }
  }
  void Schedule(std::deque<InTransit>* q, Bytes bytes, int64_t* last) {
    int64_t at = now + latency_ns;
    if (jitter_ns > 0) at += std::uniform_int_distribution<int64_t>(0, jitter_ns)(rng_);
    at = std::max(at, *last);  // a serial line keeps the order
    *last = at;
    q->push_back({at, std::move(bytes)});
  }
  void Pump() {
    Bytes out;
    link.TakeOutput(&out);
    Bytes frame;
    for (uint8_t b : out) {
      frame.push_back(b);
      if (b != 0) continue;
      Message m;
      const int copies = DecodeFrame(frame.data(), frame.size() - 1, &m) == DecodeError::kNone
                             ? Decide(m, loss_to_mcu, dup_to_mcu, to_mcu)
                             : 1;
      if (copies == 0) ++dropped_to_mcu;
      for (int c = 0; c < copies; ++c) {
        Bytes f = frame;
        Corrupt(&f, corrupt_to_mcu);
        Schedule(&to_mcu_q_, std::move(f), &last_to_mcu_);
      }
      frame.clear();
    }
    std::vector<Message> msgs;
    mcu.TakeOutput(&msgs);
    for (const Message& m : msgs) {
      if (const State* s = std::get_if<State>(&m)) states_sent.push_back({now, *s});
      const int copies = Decide(m, loss_to_host, dup_to_host, to_host);
      if (copies == 0) ++dropped_to_host;
      for (int c = 0; c < copies; ++c) {
        Bytes f = EncodeFrame(m);
        Corrupt(&f, corrupt_to_host);
        Schedule(&to_host_q_, std::move(f), &last_to_host_);
      }
    }
    link.TakeStates(&states);
    link.TakeEvents(&events);
  }
  void Step(int64_t limit) {
    ASSERT_LT(++steps_, 50'000'000) << "the bench does not advance";
    int64_t next = std::min(link.NextDeadlineNs(), limit);
    const int64_t mcu_next = mcu.NextDeadlineUs();
    if (mcu_next < kNever / 1000) next = std::min(next, mcu_next * 1000);
    if (!to_mcu_q_.empty()) next = std::min(next, to_mcu_q_.front().at);
    if (!to_host_q_.empty()) next = std::min(next, to_host_q_.front().at);
    now = std::max(now, next);
    // Everything due now, in arrival order across both directions.
    for (;;) {
      const bool m = !to_mcu_q_.empty() && to_mcu_q_.front().at <= now;
      const bool h = !to_host_q_.empty() && to_host_q_.front().at <= now;
      if (!m && !h) break;
      if (m && (!h || to_mcu_q_.front().at <= to_host_q_.front().at)) {
        const Bytes b = std::move(to_mcu_q_.front().bytes);
        to_mcu_q_.pop_front();
        mcu_parser_.Feed(b.data(), b.size(),
                         [&](const Message& x) { mcu.OnMessage(x, now / 1000); });
      } else {
        const Bytes b = std::move(to_host_q_.front().bytes);
        to_host_q_.pop_front();
        link.OnBytes(b.data(), b.size(), now);
      }
      Pump();
    }
    mcu.Tick(now / 1000);
    link.Tick(now);
    Pump();
  }

  std::mt19937_64 rng_{7};
  std::deque<InTransit> to_mcu_q_;
  std::deque<InTransit> to_host_q_;
  int64_t last_to_mcu_ = 0;
  int64_t last_to_host_ = 0;
  Parser mcu_parser_;
  uint64_t steps_ = 0;
};

// Drops the first `n` messages of type T.
template <class T>
std::function<int(const Message&)> DropFirst(int n) {
  auto left = std::make_shared<int>(n);
  return [left](const Message& m) {
    if (Is<T>(m) && *left > 0) {
      --*left;
      return 0;
    }
    return 1;
  };
}

TEST(GripperMcuLink, HandshakeThenStatesAtTheConfiguredRate) {
  LinkOptions o;
  o.state_rate_hz = 100;
  Bench b(o);
  b.Start();
  ASSERT_TRUE(b.RunUntil([&] { return b.Ready(); }, b.now + kS));
  EXPECT_EQ(b.link.counters().hellos_sent, 1u);
  EXPECT_EQ(b.link.counters().configs_sent, 1u);
  EXPECT_EQ(b.link.firmware_id(), b.mcu.options().firmware_id);
  EXPECT_EQ(b.Count(LinkEvent::Kind::kReady), 1);
  // The power-on BOOT was counted as a reset the link saw.
  EXPECT_EQ(b.link.counters().mcu_resets, 1u);
  const size_t before = b.states.size();
  b.RunUntil(b.now + kS);
  EXPECT_NEAR(static_cast<double>(b.states.size() - before), 100.0, 1.0);
  EXPECT_EQ(b.mcu.rate_hz(), 100);
  for (const StateSample& s : b.states) {
    EXPECT_EQ(s.magnet, MagnetState::kOff);
    for (float h : s.hall_mT) EXPECT_FLOAT_EQ(h, 0.5f);
  }
}

TEST(GripperMcuLink, HandshakeSurvivesLostHelloAckAndConfigAck) {
  Bench b;
  auto drop_hello_ack = DropFirst<HelloAck>(1);
  auto drop_config_ack = DropFirst<ConfigAck>(1);
  b.to_host = [&](const Message& m) { return drop_hello_ack(m) * drop_config_ack(m); };
  b.Start();
  ASSERT_TRUE(b.RunUntil([&] { return b.Ready(); }, b.now + kS));
  EXPECT_EQ(b.link.counters().hellos_sent, 2u);
  EXPECT_EQ(b.link.counters().configs_sent, 2u);
  EXPECT_EQ(b.mcu.counters().hellos, 2u);
}

// Ready, and a few STATEs in.
Bench& Connected(Bench& b) {
  b.Start();
  EXPECT_TRUE(b.RunUntil([&] { return b.Ready(); }, b.now + kS));
  b.RunUntil(b.now + 300 * kMs);
  return b;
}

TEST(GripperMcuLink, LostAckIsResentAndThePulseFiresOnce) {
  Bench b;
  Connected(b);
  b.to_host = DropFirst<PulseAck>(1);
  const int64_t asked = b.now;
  const uint16_t seq = b.link.RequestPulse(Direction::kOn, b.now);
  ASSERT_TRUE(b.RunUntil([&] { return b.Count(LinkEvent::Kind::kPulseDone) == 1; }, b.now + kS));
  EXPECT_EQ(b.dropped_to_host, 1);
  // Resent once after ack_timeout; the MCU answered the repeat from memory.
  EXPECT_EQ(b.link.counters().pulses_sent, 1u);
  EXPECT_EQ(b.link.counters().retransmissions, 1u);
  EXPECT_EQ(b.mcu.counters().repeated_pulses, 1u);
  ASSERT_EQ(b.mcu.fired().size(), 1u);
  EXPECT_EQ(b.mcu.fired()[0].seq, seq);
  const LinkEvent* done = b.Last(LinkEvent::Kind::kPulseDone);
  EXPECT_EQ(done->seq, seq);
  EXPECT_EQ(done->attempts, 2);
  EXPECT_EQ(done->latency_ns, b.link.options().ack_timeout_ns + 2 * b.latency_ns);
  EXPECT_EQ(done->t_ns - asked, done->latency_ns);
  // The magnet switched, and STATE says so.
  b.RunUntil(b.now + 100 * kMs);
  EXPECT_EQ(b.mcu.magnet(), MagnetState::kOn);
  EXPECT_EQ(b.states.back().magnet, MagnetState::kOn);
  EXPECT_FLOAT_EQ(b.states.back().hall_mT[0], 12.0f);
  EXPECT_EQ(b.states.back().pulse_count, 1u);
}

TEST(GripperMcuLink, LostPulseIsResent) {
  Bench b;
  Connected(b);
  b.to_mcu = DropFirst<Pulse>(2);
  b.link.RequestPulse(Direction::kOn, b.now);
  ASSERT_TRUE(b.RunUntil([&] { return b.Count(LinkEvent::Kind::kPulseDone) == 1; }, b.now + kS));
  EXPECT_EQ(b.link.counters().retransmissions, 2u);
  EXPECT_EQ(b.mcu.counters().repeated_pulses, 0u);
  EXPECT_EQ(b.mcu.fired().size(), 1u);
}

TEST(GripperMcuLink, DuplicateAndStaleAcksAreIgnored) {
  Bench b;
  Connected(b);
  b.dup_to_host = 1.0;  // every frame to the host twice
  const uint16_t first = b.link.RequestPulse(Direction::kOn, b.now);
  ASSERT_TRUE(b.RunUntil([&] { return b.Count(LinkEvent::Kind::kPulseDone) == 1; }, b.now + kS));
  b.RunUntil(b.now + 10 * kMs);
  EXPECT_EQ(b.link.counters().duplicate_acks, 1u);
  EXPECT_EQ(b.link.counters().pulses_done, 1u);
  b.dup_to_host = 0.0;
  // A stale "done" for the first pulse while the second is in flight (its PULSE lost) does not
  // complete the second.
  b.to_mcu = DropFirst<Pulse>(1);
  b.RunUntil(b.now + 300 * kMs);
  const uint16_t second = b.link.RequestPulse(Direction::kOff, b.now);
  EXPECT_EQ(b.link.queued_pulses(), 1u);
  b.link.OnMessage(PulseAck{first, PulseResult::kDone}, b.now);
  EXPECT_EQ(b.link.counters().duplicate_acks, 2u);
  EXPECT_EQ(b.link.counters().pulses_done, 1u);
  EXPECT_EQ(b.link.queued_pulses(), 1u);
  ASSERT_TRUE(b.RunUntil([&] { return b.Count(LinkEvent::Kind::kPulseDone) == 2; }, b.now + kS));
  EXPECT_EQ(b.Last(LinkEvent::Kind::kPulseDone)->seq, second);
  ASSERT_EQ(b.mcu.fired().size(), 2u);
  EXPECT_EQ(b.mcu.fired()[1].direction, Direction::kOff);
}

TEST(GripperMcuLink, TooSoonRequestIsHeldThenSentWhenAllowed) {
  Bench b;
  Connected(b);
  b.link.RequestPulse(Direction::kOn, b.now);
  ASSERT_TRUE(b.RunUntil([&] { return b.Count(LinkEvent::Kind::kPulseDone) == 1; }, b.now + kS));
  const int64_t first_ack = b.Last(LinkEvent::Kind::kPulseDone)->t_ns;
  b.RunUntil(first_ack + 50 * kMs);
  // 50 ms after the first: held (not sent, not dropped)...
  b.link.RequestPulse(Direction::kOff, b.now);
  EXPECT_EQ(b.link.counters().held, 1u);
  EXPECT_EQ(b.link.counters().pulses_sent, 1u);
  EXPECT_LE(b.link.NextDeadlineNs(), first_ack + 200 * kMs);
  b.RunUntil(first_ack + 200 * kMs - 1);
  EXPECT_EQ(b.link.counters().pulses_sent, 1u);
  // ...and sent exactly 0.2 s after the first pulse's ACK.
  b.RunUntil(first_ack + 200 * kMs);
  EXPECT_EQ(b.link.counters().pulses_sent, 2u);
  ASSERT_TRUE(b.RunUntil([&] { return b.Count(LinkEvent::Kind::kPulseDone) == 2; }, b.now + kS));
  // Three at once: in order, each 0.2 s (+ the round trip) after the previous one's ACK.
  b.RunUntil(b.now + 300 * kMs);
  for (Direction d : {Direction::kOn, Direction::kOff, Direction::kOn})
    b.link.RequestPulse(d, b.now);
  ASSERT_TRUE(
      b.RunUntil([&] { return b.Count(LinkEvent::Kind::kPulseDone) == 5; }, b.now + 2 * kS));
  const auto& fired = b.mcu.fired();
  ASSERT_EQ(fired.size(), 5u);
  for (size_t i = 1; i < fired.size(); ++i) {
    EXPECT_GE(fired[i].t_us - fired[i - 1].t_us, 200'000) << i;
    EXPECT_EQ(fired[i].seq, fired[i - 1].seq + 1);
  }
  EXPECT_EQ(fired[2].direction, Direction::kOn);
  EXPECT_EQ(fired[3].direction, Direction::kOff);
  EXPECT_EQ(b.mcu.counters().rejected_too_soon, 0u);
  EXPECT_EQ(b.link.counters().held, 3u);  // the second of the first pair, the last two of three
}

// An MCU whose capacitor needs longer than the host's interval says "too soon": the pulse is
// held an interval and resent, not lost.
TEST(GripperMcuLink, TooSoonAnswerHoldsAndResends) {
  FirmwareOptions fo;
  fo.min_interval_us = 300'000;
  Bench b(LinkOptions{}, fo);
  Connected(b);
  b.link.RequestPulse(Direction::kOn, b.now);
  b.link.RequestPulse(Direction::kOff, b.now);
  ASSERT_TRUE(
      b.RunUntil([&] { return b.Count(LinkEvent::Kind::kPulseDone) == 2; }, b.now + 2 * kS));
  EXPECT_EQ(b.mcu.counters().rejected_too_soon, 1u);
  EXPECT_EQ(b.link.counters().rejected_too_soon, 1u);
  EXPECT_EQ(b.Count(LinkEvent::Kind::kPulseRejected), 1);
  ASSERT_EQ(b.mcu.fired().size(), 2u);
  EXPECT_GE(b.mcu.fired()[1].t_us - b.mcu.fired()[0].t_us, 300'000);
}

TEST(GripperMcuLink, BusyAnswerIsRetried) {
  LinkOptions o;
  o.pulse_duration_ms = 320;  // longer than the interval: the next pulse finds the MCU busy
  Bench b(o);
  Connected(b);
  b.link.RequestPulse(Direction::kOn, b.now);
  b.link.RequestPulse(Direction::kOn, b.now);
  ASSERT_TRUE(
      b.RunUntil([&] { return b.Count(LinkEvent::Kind::kPulseDone) == 2; }, b.now + 2 * kS));
  EXPECT_EQ(b.link.counters().rejected_busy, 3u);  // 0.2, 0.25 and 0.3 s into a 0.32 s pulse
  EXPECT_EQ(b.link.counters().rejected_busy, b.mcu.counters().rejected_busy);
  ASSERT_EQ(b.mcu.fired().size(), 2u);
  EXPECT_GE(b.mcu.fired()[1].t_us - b.mcu.fired()[0].t_us, 320'000);
}

TEST(GripperMcuLink, McuResetMidPulseMeansHelloAndResend) {
  Bench b;
  Connected(b);
  const uint64_t resets = b.link.counters().mcu_resets;
  b.mcu.ResetAfterNextPulse();  // fires, then resets before the ACK leaves
  const uint16_t seq = b.link.RequestPulse(Direction::kOn, b.now);
  ASSERT_TRUE(
      b.RunUntil([&] { return b.Count(LinkEvent::Kind::kPulseDone) == 1; }, b.now + 2 * kS));
  EXPECT_EQ(b.link.counters().mcu_resets, resets + 1);
  EXPECT_EQ(b.link.counters().handshakes, 2u);
  EXPECT_EQ(b.link.counters().link_losses, 0u);
  // The pulse whose ACK was lost across the reset was resent, with its sequence number, after
  // the new handshake and the capacitor's charge time; it fired again (same direction).
  ASSERT_EQ(b.mcu.fired().size(), 2u);
  EXPECT_EQ(b.mcu.fired()[0].seq, seq);
  EXPECT_EQ(b.mcu.fired()[1].seq, seq);
  EXPECT_EQ(b.mcu.fired()[1].direction, Direction::kOn);
  EXPECT_GE(b.mcu.fired()[1].t_us - b.mcu.fired()[0].t_us, 200'000);
  EXPECT_EQ(b.mcu.counters().rejected_too_soon, 0u);
  // The last events in order: reset, ready, done.
  ASSERT_GE(b.events.size(), 3u);
  std::vector<LinkEvent::Kind> tail;
  for (size_t i = b.events.size() - 3; i < b.events.size(); ++i) tail.push_back(b.events[i].kind);
  EXPECT_EQ(tail, (std::vector<LinkEvent::Kind>{LinkEvent::Kind::kMcuReset, LinkEvent::Kind::kReady,
                                                LinkEvent::Kind::kPulseDone}));
  b.RunUntil(b.now + 100 * kMs);
  EXPECT_EQ(b.states.back().magnet, MagnetState::kOn);
  EXPECT_EQ(b.states.back().pulse_count, 1u);  // counted since the reset
}

TEST(GripperMcuLink, ResetWithItsBootLostIsFoundByTheSilence) {
  Bench b;
  Connected(b);
  b.to_host = [](const Message& m) { return Is<Boot>(m) ? 0 : 1; };
  b.mcu.PowerOn(b.now / 1000, ResetCause::kBrownOut);  // silent until a HELLO
  const int64_t reset_at = b.now;
  ASSERT_TRUE(b.RunUntil([&] { return b.link.counters().link_losses == 1; }, b.now + 2 * kS));
  EXPECT_LE(b.now - reset_at, b.link.options().link_timeout_ns + 25 * kMs);
  ASSERT_TRUE(b.RunUntil([&] { return b.Ready(); }, b.now + kS));
  b.link.RequestPulse(Direction::kOn, b.now);
  ASSERT_TRUE(b.RunUntil([&] { return b.Count(LinkEvent::Kind::kPulseDone) == 1; }, b.now + kS));
  EXPECT_EQ(b.mcu.fired().size(), 1u);
}

TEST(GripperMcuLink, RetryLimitLosesTheLinkButKeepsThePulse) {
  Bench b;
  Connected(b);
  bool cut = true;
  b.to_mcu = [&](const Message&) { return cut ? 0 : 1; };
  b.link.RequestPulse(Direction::kOn, b.now);
  const LinkOptions& o = b.link.options();
  ASSERT_TRUE(b.RunUntil([&] { return b.link.counters().link_losses == 1; }, b.now + kS));
  EXPECT_EQ(b.link.counters().retransmissions, static_cast<uint64_t>(o.max_retries));
  EXPECT_EQ(b.link.state(), LinkState::kHello);
  b.RunUntil(b.now + 200 * kMs);  // HELLOs into the void
  cut = false;
  ASSERT_TRUE(b.RunUntil([&] { return b.Count(LinkEvent::Kind::kPulseDone) == 1; }, b.now + kS));
  EXPECT_EQ(b.mcu.fired().size(), 1u);
  EXPECT_EQ(b.link.counters().expired, 0u);
}

TEST(GripperMcuLink, PulseIsGivenUpAfterItsExpiry) {
  Bench b;
  Connected(b);
  b.to_mcu = [](const Message&) { return 0; };
  const int64_t asked = b.now;
  b.link.RequestPulse(Direction::kOn, b.now);
  ASSERT_TRUE(
      b.RunUntil([&] { return b.Count(LinkEvent::Kind::kPulseFailed) == 1; }, b.now + 5 * kS));
  EXPECT_EQ(b.now - asked, b.link.options().pulse_expiry_ns);
  EXPECT_EQ(b.link.counters().expired, 1u);
  EXPECT_EQ(b.link.queued_pulses(), 0u);
  EXPECT_NE(b.Last(LinkEvent::Kind::kPulseFailed)->detail.find("not acknowledged within 2 s"),
            std::string::npos)
      << b.Last(LinkEvent::Kind::kPulseFailed)->detail;
  EXPECT_TRUE(b.mcu.fired().empty());
}

TEST(GripperMcuLink, QueueOverflowDropsTheOldestWaiting) {
  LinkOptions o;
  o.max_queued_pulses = 3;
  Bench b(o);
  Connected(b);
  std::vector<uint16_t> seqs;
  for (int i = 0; i < 5; ++i) seqs.push_back(b.link.RequestPulse(Direction::kOn, b.now));
  EXPECT_EQ(b.link.counters().dropped, 2u);
  ASSERT_TRUE(b.RunUntil([&] { return b.link.queued_pulses() == 0; }, b.now + 2 * kS));
  EXPECT_EQ(b.Count(LinkEvent::Kind::kPulseDropped), 2);
  ASSERT_EQ(b.mcu.fired().size(), 3u);
  // The one in flight stays; the next two waiting ones made room.
  EXPECT_EQ(b.mcu.fired()[0].seq, seqs[0]);
  EXPECT_EQ(b.mcu.fired()[1].seq, seqs[3]);
  EXPECT_EQ(b.mcu.fired()[2].seq, seqs[4]);
}

TEST(GripperMcuLink, OtherProtocolVersionOrRateIsIncompatible) {
  FirmwareOptions fo;
  fo.version = 2;
  Bench b(LinkOptions{}, fo);
  b.Start();
  ASSERT_TRUE(b.RunUntil([&] { return b.link.state() == LinkState::kIncompatible; }, b.now + kS));
  ASSERT_EQ(b.Count(LinkEvent::Kind::kIncompatible), 1);
  EXPECT_NE(b.Last(LinkEvent::Kind::kIncompatible)->detail.find("protocol version 2"),
            std::string::npos);
  b.link.RequestPulse(Direction::kOn, b.now);
  b.RunUntil(b.now + 500 * kMs);
  EXPECT_EQ(b.link.counters().pulses_sent, 0u);
  EXPECT_EQ(b.link.counters().states, 0u);

  LinkOptions o;
  o.state_rate_hz = 1001;  // beyond what the MCU does (Validate() would refuse it too)
  Bench c(o);
  c.Start();
  ASSERT_TRUE(c.RunUntil([&] { return c.link.state() == LinkState::kIncompatible; }, c.now + kS));
  EXPECT_NE(c.Last(LinkEvent::Kind::kIncompatible)->detail.find("rejected a STATE rate of 1001 Hz"),
            std::string::npos);
}

// The case: 20 % of frames lost each way (plus duplicates and corruption): every pulse
// still fires exactly once, in order, 0.2 s apart at least.
TEST(GripperMcuLink, TwentyPercentLossEachWayEveryPulseExactlyOnce) {
  for (uint64_t seed : {1, 2, 3}) {
    SCOPED_TRACE(seed);
    FirmwareOptions fo;
    fo.seed = seed;
    Bench b(LinkOptions{}, fo);
    b.loss_to_host = b.loss_to_mcu = 0.2;
    b.dup_to_host = b.dup_to_mcu = 0.05;
    b.corrupt_to_host = b.corrupt_to_mcu = 0.02;
    b.jitter_ns = 2 * kMs;
    Connected(b);
    std::mt19937_64 rng(seed);
    std::vector<Direction> asked;
    for (int i = 0; i < 100; ++i) {
      // Some too soon, some not: 0.1 to 0.6 s between requests.
      b.RunUntil(b.now + std::uniform_int_distribution<int64_t>(100, 600)(rng) * kMs);
      const Direction d = i % 2 ? Direction::kOff : Direction::kOn;
      b.link.RequestPulse(d, b.now);
      asked.push_back(d);
      // The queue never overflows here: wait while it is full.
      b.RunUntil([&] { return b.link.queued_pulses() < b.link.options().max_queued_pulses; },
                 b.now + 5 * kS);
    }
    ASSERT_TRUE(b.RunUntil([&] { return b.link.queued_pulses() == 0; }, b.now + 30 * kS));
    const LinkCounters& c = b.link.counters();
    EXPECT_EQ(c.pulses_done, 100u);
    EXPECT_EQ(c.expired + c.dropped + c.rejected_invalid, 0u);
    EXPECT_EQ(c.link_losses, 0u);
    EXPECT_GT(c.retransmissions, 20u);
    EXPECT_GT(c.duplicate_acks, 0u);
    EXPECT_GT(b.link.parser().crc_errors + b.link.parser().cobs_errors, 0u);
    const auto& fired = b.mcu.fired();
    ASSERT_EQ(fired.size(), 100u);  // exactly once each
    for (size_t i = 0; i < fired.size(); ++i) {
      EXPECT_EQ(fired[i].seq, static_cast<uint16_t>(i + 1));
      EXPECT_EQ(fired[i].direction, asked[i]);
      if (i > 0) {
        EXPECT_GE(fired[i].t_us - fired[i - 1].t_us, 200'000);
      }
    }
    EXPECT_GT(b.mcu.counters().repeated_pulses, 0u);
    EXPECT_EQ(b.mcu.counters().rejected_too_soon, 0u);
    std::printf(
        "seed %llu: 100 pulses, %llu retransmissions, %llu duplicate ACKs, %llu repeats "
        "answered by the MCU, %d + %d frames lost\n",
        static_cast<unsigned long long>(seed), static_cast<unsigned long long>(c.retransmissions),
        static_cast<unsigned long long>(c.duplicate_acks),
        static_cast<unsigned long long>(b.mcu.counters().repeated_pulses), b.dropped_to_host,
        b.dropped_to_mcu);
  }
}

// Stamps are the MCU's reading times on the host clock: late by the least transport delay
// only, through the wrap of the MCU's 32-bit microseconds.
TEST(GripperMcuLink, StatesAreStampedWithTheMcuTimeThroughTheWrap) {
  FirmwareOptions fo;
  fo.time_at_boot_us = 0xFFFFFFFFu - 1'500'000;  // wraps 1.5 s after boot
  Bench b(LinkOptions{}, fo);
  b.jitter_ns = 3 * kMs;
  Connected(b);
  b.RunUntil(b.now + 3 * kS);
  ASSERT_GT(b.states.size(), 100u);
  EXPECT_EQ(b.link.mcu_clock().wraps(), 1u);
  EXPECT_EQ(b.link.counters().time_jumps, 0u);
  // Match each sample to its send time by MCU time.
  size_t matched = 0;
  int64_t worst = 0;
  for (const StateSample& s : b.states) {
    for (const auto& sent : b.states_sent) {
      if (sent.state.mcu_time_us != static_cast<uint32_t>(s.mcu_time_us)) continue;
      const int64_t error = s.stamp_ns - (sent.t_ns + b.latency_ns);
      worst = std::max(worst, std::abs(error));
      EXPECT_LE(s.stamp_ns, s.rx_ns);
      ++matched;
      break;
    }
  }
  EXPECT_EQ(matched, b.states.size());
  // After the first readings the offset estimate holds the least delay seen: within the jitter
  // and the microsecond rounding of the MCU clock.
  EXPECT_LE(worst, b.jitter_ns + 1000);
  for (size_t i = 1; i < b.states.size(); ++i) {
    EXPECT_GT(b.states[i].stamp_ns, b.states[i - 1].stamp_ns);
    EXPECT_GT(b.states[i].mcu_time_us, b.states[i - 1].mcu_time_us);
  }
}

TEST(GripperMcuClock, UnwrapsOffsetsAndRestartsOnAJumpBack) {
  McuClock c(kS);
  // Arrivals 2, 0 and 1 ms after host0 + the MCU time: the offset is the least, host0.
  const int64_t host0 = 100 * kS;
  EXPECT_EQ(c.Map(1000, host0 + 3 * kMs), host0 + 3 * kMs);
  EXPECT_EQ(c.Map(21000, host0 + 20 * kMs + 1 * kMs), host0 + 20 * kMs + 1 * kMs);
  EXPECT_EQ(c.Map(41000, host0 + 40 * kMs + 2 * kMs), host0 + 40 * kMs + 1 * kMs);
  EXPECT_EQ(c.offset_ns(), host0);
  // Through the wrap: 0xFFFFFF00 -> 0x100 is 512 us later.
  McuClock w(kS);
  const int64_t a = w.Map(0xFFFFFF00u, host0);
  const int64_t b = w.Map(0x100u, host0 + 512'000);
  EXPECT_EQ(b - a, 512'000);
  EXPECT_EQ(w.wraps(), 1u);
  EXPECT_EQ(w.unwrapped_us(), (int64_t{1} << 32) + 0x100);
  // A silence longer than half the wrap period (40 min): the host's clock says how many wraps.
  const int64_t later = host0 + 512'000 + 2400 * kS;
  const uint32_t mcu_later = static_cast<uint32_t>(0x100u + 2'400'000'000u);
  EXPECT_EQ(w.Map(mcu_later, later) - b, 2400 * kS);
  EXPECT_EQ(w.jumps(), 0u);
  // Time going back (a reset whose BOOT was lost; modulo 2^32 it looks 31.6 min ahead): the
  // mapping restarts at that reading.
  const int64_t t = w.Map(5000, later + 20 * kMs);
  EXPECT_EQ(w.jumps(), 1u);
  EXPECT_EQ(t, later + 20 * kMs);
  EXPECT_EQ(w.unwrapped_us(), 5000);
}

TEST(GripperMcuClock, FollowsADriftingOscillatorAndNeverStampsTheFuture) {
  McuClock c(kS);
  // The MCU's oscillator 1 % slow: its microseconds are 1.01 of the host's... and delays vary.
  std::mt19937_64 rng(3);
  int64_t last = 0;
  int64_t worst = 0;
  for (int i = 0; i < 3000; ++i) {  // 60 s at 50 Hz
    const int64_t host = 50 * kS + i * 20 * kMs;
    const uint32_t mcu = static_cast<uint32_t>(static_cast<double>(i) * 20000.0 / 1.01);
    const int64_t delay = 500'000 + std::uniform_int_distribution<int64_t>(0, 2'000'000)(rng);
    const int64_t stamp = c.Map(mcu, host + delay);
    EXPECT_LE(stamp, host + delay);
    EXPECT_GE(stamp, last);
    last = stamp;
    if (i > 100) worst = std::max(worst, std::abs(stamp - (host + 500'000)));
  }
  // Drift over the 1 s window (10 ms at 1 %) bounds the error, plus the delay's spread.
  EXPECT_LE(worst, 10 * kMs + 2 * kMs);
}

}  // namespace
}  // namespace magpie::gripper_mcu
