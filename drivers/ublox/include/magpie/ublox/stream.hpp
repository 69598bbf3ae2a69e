// The receiver's byte stream to epochs: parser -> decoders -> epoch assembler, with the counters
// of every stage. What the driver's reader thread runs on each read; pure, so the fuzz tests and
// the benchmark run exactly this.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "magpie/ublox/fix.hpp"
#include "magpie/ublox/messages.hpp"
#include "magpie/ublox/ubx.hpp"

namespace magpie::ublox {

struct StreamCounters {
  ParserCounters parser;
  AssemblerCounters assembler;
  uint64_t nav_pvt = 0;         // NAV-PVT decoded
  uint64_t nav_hpposllh = 0;    // NAV-HPPOSLLH decoded
  uint64_t acks = 0;            // ACK-ACK
  uint64_t naks = 0;            // ACK-NAK
  uint64_t other_frames = 0;    // valid frames of other messages (ignored)
  uint64_t rejected_pvt = 0;    // NAV-PVT with a bad length or out-of-range values
  uint64_t rejected_hppos = 0;  // NAV-HPPOSLLH likewise (or an unknown version)
  uint64_t rejected_ack = 0;    // ACK with a bad length
  uint64_t rejected() const { return rejected_pvt + rejected_hppos + rejected_ack; }
};

class UbxStream {
 public:
  UbxStream(bool high_precision, int64_t max_wait_ns,
            size_t max_payload = UbxParser::kDefaultMaxPayload)
      : parser_(max_payload), assembler_(high_precision, max_wait_ns) {}
  UbxStream(const UbxStream&) = delete;  // the parser callback holds `this`
  UbxStream& operator=(const UbxStream&) = delete;

  // Bytes that arrived at `arrival_ns`. Completed epochs are appended to `fixes`; ACK-ACK /
  // ACK-NAK to `acks` when given.
  void Feed(const uint8_t* data, size_t n, int64_t arrival_ns, std::vector<GnssFix>* fixes,
            std::vector<Ack>* acks = nullptr);
  void Expire(int64_t now_ns, std::vector<GnssFix>* fixes) { assembler_.Expire(now_ns, fixes); }
  // Forget pending bytes and half epochs (after the port's input was flushed).
  void Reset();

  // A NAV-PVT is waiting for its NAV-HPPOSLLH (Expire() will hand it out).
  bool waiting() const { return assembler_.waiting(); }
  bool hp_waiting() const { return assembler_.hp_waiting(); }
  StreamCounters counters() const;
  // Why the last rejected message was rejected (one line), empty if none was.
  const std::string& last_rejection() const { return last_rejection_; }

 private:
  UbxParser parser_;
  EpochAssembler assembler_;
  StreamCounters counters_;  // parser and assembler parts filled in by counters()
  std::string last_rejection_;
  std::string why_;
  // Per-Feed context for the parser callback.
  int64_t arrival_ns_ = 0;
  std::vector<GnssFix>* fixes_ = nullptr;
  std::vector<Ack>* acks_ = nullptr;
  UbxParser::Callback on_frame_;
};

}  // namespace magpie::ublox
