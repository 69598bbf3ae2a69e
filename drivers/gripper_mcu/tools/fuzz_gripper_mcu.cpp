// magpie_fuzz_gripper_mcu [--inputs N] [--seed S]: the gripper MCU protocol's parser and link
// fuzzed with random, truncated and damaged streams (magpie/gripper_mcu/fuzz.hpp says what is
// checked). Prints the counts; exit 0 when nothing was violated, 1 otherwise, 2 on usage errors.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "magpie/gripper_mcu/fuzz.hpp"

namespace {

bool ParseCount(const char* text, uint64_t* out) {
  char* end = nullptr;
  const double v = std::strtod(text, &end);  // accepts 1e6
  if (end == text || *end != '\0' || !(v >= 0) || v > 1e15) return false;
  *out = static_cast<uint64_t>(v);
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  uint64_t inputs = 1'000'000;
  uint64_t seed = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if ((a == "--inputs" || a == "--seed") && i + 1 < argc) {
      uint64_t* target = a == "--inputs" ? &inputs : &seed;
      if (!ParseCount(argv[++i], target)) {
        std::fprintf(stderr, "%s: expected a non-negative integer, got '%s'\n", a.c_str(), argv[i]);
        return 2;
      }
    } else {
      std::fprintf(stderr, "usage: %s [--inputs N (default 1e6)] [--seed S (default 1)]\n",
                   argv[0]);
      return 2;
    }
  }
  magpie::gripper_mcu::FuzzStats s;
  const auto t0 = std::chrono::steady_clock::now();
  magpie::gripper_mcu::RunFuzz(seed, inputs, &s);
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto& p = s.parser;
  std::printf("inputs %llu (seed %llu), %llu bytes, %.1f s\n",
              static_cast<unsigned long long>(s.inputs), static_cast<unsigned long long>(seed),
              static_cast<unsigned long long>(s.bytes), wall_s);
  std::printf(
      "frames put in %llu (%llu of them in damaged inputs); frames seen %llu: ok %llu, cobs %llu, "
      "short %llu, "
      "crc %llu, unknown type %llu, length %llu, out of range %llu, oversize %llu\n",
      static_cast<unsigned long long>(s.frames_in),
      static_cast<unsigned long long>(s.damaged_frames), static_cast<unsigned long long>(p.frames),
      static_cast<unsigned long long>(p.ok), static_cast<unsigned long long>(p.cobs_errors),
      static_cast<unsigned long long>(p.short_frames),
      static_cast<unsigned long long>(p.crc_errors),
      static_cast<unsigned long long>(p.unknown_types),
      static_cast<unsigned long long>(p.length_errors),
      static_cast<unsigned long long>(p.out_of_range), static_cast<unsigned long long>(p.oversize));
  std::printf(
      "messages decoded %llu, undetected damage (CRC-16 collisions) %llu, link STATE samples "
      "%llu\n",
      static_cast<unsigned long long>(s.messages), static_cast<unsigned long long>(s.undetected),
      static_cast<unsigned long long>(s.link_states));
  std::printf(
      "violations %llu: chunking %llu, counters %llu, intact frames %llu, bad states "
      "(NaN/range/future/backwards) %llu\n",
      static_cast<unsigned long long>(s.violations()),
      static_cast<unsigned long long>(s.chunking_mismatches),
      static_cast<unsigned long long>(s.counter_mismatches),
      static_cast<unsigned long long>(s.intact_mismatches),
      static_cast<unsigned long long>(s.bad_states));
  return s.violations() == 0 ? 0 : 1;
}
