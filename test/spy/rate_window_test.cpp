#include "magpie/spy/rate_window.hpp"

#include <gtest/gtest.h>

namespace magpie::spy {
namespace {

TEST(RateWindow, RateIntervalsAndBandwidth) {
  RateWindow w(100);
  for (int i = 0; i <= 20; ++i) w.Add(i * 50'000'000LL, 1000);  // 20 Hz, 1 kB
  const RateSummary s = w.Summary();
  EXPECT_EQ(s.samples, 21u);
  EXPECT_NEAR(s.rate_hz, 20.0, 1e-9);
  EXPECT_NEAR(s.min_s, 0.05, 1e-12);
  EXPECT_NEAR(s.max_s, 0.05, 1e-12);
  EXPECT_NEAR(s.stddev_s, 0.0, 1e-6);
  EXPECT_NEAR(s.bytes_per_s, 21 * 1000 / 1.0, 1e-6);
  EXPECT_EQ(s.mean_bytes, 1000.0);
}

TEST(RateWindow, KeepsOnlyTheLastSamples) {
  RateWindow w(10);
  for (int i = 0; i < 100; ++i) w.Add(i * (i < 50 ? 1'000'000'000LL : 100'000'000LL), 1);
  EXPECT_EQ(w.Summary().samples, 10u);
  EXPECT_EQ(RateWindow(10).Summary().rate_hz, 0.0);  // no samples: no rate, no crash
}

}  // namespace
}  // namespace magpie::spy
