// magpie_fuzz_ublox [--inputs N] [--seed S]: runs N fuzz inputs (default 10^6) through the UBX
// parser, decoders, epoch assembler and NavSatFix mapping with every check of fuzz_inputs.hpp;
// prints the totals. Exit 0 if no check failed, 1 otherwise, 2 on a usage error.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "fuzz_inputs.hpp"

int main(int argc, char** argv) {
  uint64_t inputs = 1'000'000;
  uint64_t seed = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    char* end = nullptr;
    if ((a == "--inputs" || a == "--seed") && i + 1 < argc) {
      const unsigned long long v = std::strtoull(argv[++i], &end, 10);
      if (end == argv[i] || *end != '\0') {
        std::fprintf(stderr, "%s: expected a non-negative integer, got '%s'\n", a.c_str(), argv[i]);
        return 2;
      }
      (a == "--inputs" ? inputs : seed) = v;
    } else {
      std::fprintf(stderr, "usage: magpie_fuzz_ublox [--inputs N] [--seed S]\n");
      return 2;
    }
  }
  magpie::ublox::fuzz::Totals totals;
  const auto t0 = std::chrono::steady_clock::now();
  for (uint64_t i = 0; i < inputs; ++i) {
    magpie::ublox::fuzz::Run(magpie::ublox::fuzz::MakeInput(seed, i), i, &totals);
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("%s\nseed %llu, %.1f s\n", magpie::ublox::fuzz::Report(totals).c_str(),
              static_cast<unsigned long long>(seed), s);
  return totals.violations == 0 && totals.non_finite == 0 ? 0 : 1;
}
