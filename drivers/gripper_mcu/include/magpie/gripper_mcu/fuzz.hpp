// Fuzzing of the gripper MCU protocol's parser and of the link on top of it, shared by the unit
// test (10^5 inputs) and the magpie_fuzz_gripper_mcu tool (10^6 and more).
//
// Each input is a byte stream of one of six shapes: random bytes (zeros frequent); valid frames
// of every type; valid frames truncated at random points; valid frames with bits flipped, bytes
// replaced, inserted or deleted; forged frames (a correct CRC around a random type, length and
// fields, to reach the checks behind the CRC) between valid ones; a mix of these. Each is fed to a
// fresh Parser in one call and again in random chunks, and to a GripperLink after a handshake, and
// these are checked:
//   - the chunked feed decodes the same messages and counts the same as the one-shot feed;
//   - frames == ok + errors, ok == messages delivered, bytes == the input's size;
//   - an input of intact frames decodes to exactly those messages, byte for byte on re-encoding;
//   - every message decoded from a damaged input is one of the frames put in (otherwise it is a
//     CRC-16 collision: counted as undetected, expected about once per 65536 damaged frames whose
//     length and fields also happen to be valid; not a violation);
//   - no STATE from the link with a non-finite or out-of-range Hall value, a stamp after its
//     arrival, or a stamp going backwards.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "magpie/gripper_mcu/protocol.hpp"

namespace magpie::gripper_mcu {

struct FuzzStats {
  uint64_t inputs = 0;
  uint64_t bytes = 0;
  uint64_t frames_in = 0;       // valid frames put into the inputs
  uint64_t messages = 0;        // messages decoded (one-shot feeds)
  uint64_t damaged_frames = 0;  // frames put into inputs that were then damaged
  uint64_t undetected = 0;      // decoded messages that were never put in (CRC collisions)
  uint64_t link_states = 0;     // STATE samples the link produced
  ParserCounters parser;        // summed over the one-shot feeds
  // Violations (each should be 0):
  uint64_t chunking_mismatches = 0;
  uint64_t counter_mismatches = 0;
  uint64_t intact_mismatches = 0;  // intact frames not decoded exactly
  uint64_t bad_states = 0;         // non-finite / out-of-range / future / backwards
  uint64_t violations() const {
    return chunking_mismatches + counter_mismatches + intact_mismatches + bad_states;
  }
};

// A random message of any type with every field in its valid range.
Message RandomMessage(std::mt19937_64& rng);

// Runs `inputs` inputs from `seed`; adds to *stats.
void RunFuzz(uint64_t seed, uint64_t inputs, FuzzStats* stats);

}  // namespace magpie::gripper_mcu
