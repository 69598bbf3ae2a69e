// The parser, decoders, epoch assembler and NavSatFix mapping under 10^5 fuzz inputs (random
// bytes, receiver streams with flipped / truncated / garbage-prefixed / duplicated frames, and
// well-framed messages with random or extreme field values), fed in random chunkings: no
// crash, no non-finite value anywhere, the byte and message accounting of every stage exact,
// every intact NAV-PVT / NAV-HPPOSLLH / ACK recovered (fuzz_inputs.hpp). magpie_fuzz_ublox runs
// the same for 10^6 and more.
#include <gtest/gtest.h>

#include <cstdio>

#include "fuzz_inputs.hpp"

namespace magpie::ublox {
namespace {

TEST(UbloxFuzz, HundredThousandInputsKeepEveryInvariant) {
  constexpr uint64_t kInputs = 100'000;
  fuzz::Totals t;
  for (uint64_t i = 0; i < kInputs; ++i) fuzz::Run(fuzz::MakeInput(7, i), i, &t);
  std::printf("%s\n", fuzz::Report(t).c_str());
  EXPECT_EQ(t.inputs, kInputs);
  EXPECT_EQ(t.violations, 0u) << t.first_violation;
  EXPECT_EQ(t.non_finite, 0u);
  // Every path was exercised.
  const ParserCounters& p = t.stream.parser;
  EXPECT_GT(p.checksum_errors, 1000u);
  EXPECT_GT(p.truncated_frames, 1000u);
  EXPECT_GT(p.oversize_frames, 1000u);
  EXPECT_GT(t.stream.rejected_pvt, 1000u);
  EXPECT_GT(t.stream.rejected_hppos, 1000u);
  EXPECT_GT(t.stream.assembler.paired, 1000u);
  EXPECT_GT(t.stream.assembler.pvt_only, 1000u);
  EXPECT_GT(t.mapped_fix, 1000u);
  EXPECT_GT(t.mapped_no_fix, 1000u);
  EXPECT_GT(t.mapped_rejected, 100u);
  // Intact frames: all recovered but those in the rare inputs where a broken frame passed the
  // 16-bit checksum.
  EXPECT_GE(static_cast<double>(t.recovered_frames), 0.999 * static_cast<double>(t.expected_frames));
  EXPECT_LT(t.bogus_inputs, 50u);
}

TEST(UbloxFuzz, InputsAreReproducibleFromSeedAndIndex) {
  const fuzz::Input a = fuzz::MakeInput(3, 12345);
  const fuzz::Input b = fuzz::MakeInput(3, 12345);
  EXPECT_EQ(a.bytes, b.bytes);
  EXPECT_EQ(a.chunks, b.chunks);
  EXPECT_NE(fuzz::MakeInput(3, 12346).bytes, a.bytes);
}

}  // namespace
}  // namespace magpie::ublox
