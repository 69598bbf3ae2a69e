// Fuzz inputs for the UBX parser, decoders, epoch assembler and NavSatFix mapping, and the
// checks run on each: shared by the fuzz test (10^5 inputs) and magpie_fuzz_ublox (10^6+).
//
// Each input is reproducible from (seed, index) alone and is one of:
//   random bytes      any byte values, any length (0..600), fed in random chunks;
//   mutated stream    epochs as a receiver sends them (NAV-PVT, NAV-HPPOSLLH, ACKs, other UBX
//                     messages, NMEA sentences) where frames are changed in 1-3 bytes, cut short,
//                     preceded by garbage or by a cut copy; the intact frames are the expectation;
//   random payloads   well-framed NAV-PVT / NAV-HPPOSLLH / ACK (correct checksum) with random
//                     or extreme field values and lengths: the decoders' range checks.
// Checks: the parser's byte accounting (bytes = frame bytes + discarded + pending), resyncs and
// broken candidates consistent with the discarded bytes, every valid frame decoded or rejected,
// the assembler's NAV-PVT / NAV-HPPOSLLH accounting, no non-finite value in any fix or mapped
// NavSatFix, status / covariance type among the defined ones; for mutated streams, the intact
// frames delivered in order and nothing else, every intact NAV-PVT / NAV-HPPOSLLH / ACK among
// them (unless a broken frame passed the 16-bit checksum by chance: counted as a "bogus" input,
// not a failure).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "magpie/ublox/stream.hpp"

namespace magpie::ublox::fuzz {

enum class Kind { kRandomBytes = 0, kMutatedStream = 1, kRandomPayloads = 2 };
constexpr int kKinds = 3;
const char* ToString(Kind k);

struct Input {
  Kind kind = Kind::kRandomBytes;
  bool high_precision = true;
  std::vector<uint8_t> bytes;
  std::vector<size_t> chunks;  // sizes, summing to bytes.size()
  bool has_expectation = false;
  std::vector<std::vector<uint8_t>> expected_frames;  // whole frames, in stream order
  // Per expected frame: a message with a trusted header (parser), which must be delivered;
  // others (messages the driver does not decode) may yield to a valid frame inside them.
  std::vector<bool> expected_required;
};

Input MakeInput(uint64_t seed, uint64_t index);

struct Totals {
  uint64_t inputs = 0;
  uint64_t per_kind[kKinds] = {};
  uint64_t bytes = 0;
  StreamCounters stream;       // summed over inputs
  uint64_t fixes = 0;          // epochs out of the assembler
  uint64_t mapped_fix = 0;     // ... mapped to a NavSatFix with a position
  uint64_t mapped_no_fix = 0;  // ... mapped to NO_FIX
  uint64_t mapped_rejected = 0;
  uint64_t expected_frames = 0;   // intact frames in mutated streams
  uint64_t recovered_frames = 0;  // ... delivered by the parser
  uint64_t bogus_inputs = 0;      // a broken frame passed the checksum by chance
  uint64_t non_finite = 0;        // must stay 0
  uint64_t violations = 0;        // must stay 0
  std::string first_violation;
};

// Runs `in` through the parser and the stream and checks it; adds to `totals`. Returns false on
// a violation (also counted, the first one described in totals->first_violation).
bool Run(const Input& in, uint64_t index, Totals* totals);

// Multi-line summary.
std::string Report(const Totals& t);

}  // namespace magpie::ublox::fuzz
