// Pre-flight checks (components/preflight): every condition refuses on its own with a line that
// names it, and passes when it holds; rates over a sliding window, judged only once the window is
// full; stale statuses; option validation.
#include "magpie/preflight/preflight.hpp"

#include <gtest/gtest.h>

#include <functional>
#include <string>

namespace magpie::preflight {
namespace {

constexpr int64_t kMs = 1'000'000;

// Feeds every input of a healthy MAV from t0 to t1 (ms), at the simulator's rates.
void Healthy(PreflightChecker* c, int64_t t0_ms, int64_t t1_ms, const std::function<bool(Stream)>& skip = {}) {
  const struct {
    Stream s;
    int period_ms;
  } streams[] = {{Stream::kImu, 5},     {Stream::kMagnetometer, 20}, {Stream::kVio, 50}, {Stream::kCamera, 100},
                 {Stream::kGripper, 20}, {Stream::kBattery, 100}};
  for (int64_t t = t0_ms; t <= t1_ms; ++t) {
    for (const auto& x : streams) {
      if (t % x.period_ms == 0 && !(skip && skip(x.s))) c->OnSample(x.s, t * kMs);
    }
    if (t % 100 == 0) {
      if (!(skip && skip(Stream::kGnss))) c->OnGnss(t * kMs, {2, 0.02});
      c->OnEstimator(t * kMs, {true, "nominal"});
      c->OnFcu(t * kMs, {true, false, true, "OFFBOARD"});
    }
  }
}

std::string Lines(const PreflightReport& r) {
  std::string s;
  for (const auto& f : r.failures) s += f + "\n";
  return s;
}

TEST(Preflight, AHealthyMavPassesEveryCheckOnceTheWindowIsFull) {
  PreflightOptions o;
  o.require_fcu = true;
  PreflightChecker c(o);
  Healthy(&c, 0, 500);
  PreflightReport r = c.Evaluate(500 * kMs);
  EXPECT_FALSE(r.ok) << "half a window of inputs is not judged";
  EXPECT_NE(Lines(r).find("imu: not judged yet (less than 1.0 s of inputs)"), std::string::npos) << Lines(r);
  Healthy(&c, 501, 3000);
  r = c.Evaluate(3000 * kMs);
  EXPECT_TRUE(r.ok) << Lines(r);
  EXPECT_EQ(r.checks, 7 + 1 + 1 + 1);  // seven rates, estimator, gnss fix, fcu
}

TEST(Preflight, EachMissingOrSlowStreamRefusesAndIsNamed) {
  for (int i = 0; i < kStreams; ++i) {
    const Stream missing = static_cast<Stream>(i);
    PreflightChecker c{PreflightOptions()};
    Healthy(&c, 0, 3000, [&](Stream s) { return s == missing; });
    const PreflightReport r = c.Evaluate(3000 * kMs);
    ASSERT_FALSE(r.ok) << StreamName(missing);
    ASSERT_GE(r.failures.size(), 1u);
    const std::string expected = std::string(StreamName(missing)) + ": nothing for 1.0 s, needs >= ";
    EXPECT_EQ(r.failures.front().rfind(expected, 0), 0u) << r.failures.front();
  }
  // Slow, not absent: the IMU at 50 Hz against 100 Hz.
  PreflightChecker c{PreflightOptions()};
  Healthy(&c, 0, 3000, [](Stream s) { return s == Stream::kImu; });
  for (int64_t t = 2000; t <= 3000; t += 20) c.OnSample(Stream::kImu, t * kMs);
  const PreflightReport r = c.Evaluate(3000 * kMs);
  ASSERT_EQ(r.failures.size(), 1u) << Lines(r);
  EXPECT_EQ(r.failures[0], "imu: 51.0 Hz over the last 1.0 s, needs >= 100 Hz");
  // A stream that stopped 1.5 s ago fails again, however fast it was.
  PreflightChecker d{PreflightOptions()};
  Healthy(&d, 0, 3000);
  ASSERT_TRUE(d.Evaluate(3000 * kMs).ok);
  Healthy(&d, 3001, 4500, [](Stream s) { return s == Stream::kCamera; });
  EXPECT_EQ(d.Evaluate(4500 * kMs).failures, std::vector<std::string>{"camera: nothing for 1.0 s, needs >= 4 Hz"});
}

TEST(Preflight, ARateOfZeroDisablesItsCheck) {
  PreflightOptions o;
  o.min_rate_hz[static_cast<int>(Stream::kCamera)] = 0.0;
  PreflightChecker c(o);
  Healthy(&c, 0, 3000, [](Stream s) { return s == Stream::kCamera; });
  const PreflightReport r = c.Evaluate(3000 * kMs);
  EXPECT_TRUE(r.ok) << Lines(r);
  EXPECT_EQ(r.checks, 6 + 1 + 1);
}

TEST(Preflight, TheEstimatorMustBeNominalAndItsStatusFresh) {
  PreflightChecker none{PreflightOptions()};
  Healthy(&none, 0, 3000);
  ASSERT_TRUE(none.Evaluate(3000 * kMs).ok);
  none.OnEstimator(3000 * kMs, {false, "vio_lost"});
  EXPECT_EQ(none.Evaluate(3000 * kMs).failures, std::vector<std::string>{"estimator: vio_lost, needs nominal"});
  PreflightChecker c{PreflightOptions()};
  Healthy(&c, 0, 3000);
  // Inputs stop at 3 s except the rates; the estimator's status ages past 3 s.
  for (int64_t t = 3001; t <= 7000; ++t) {
    if (t % 5 == 0) c.OnSample(Stream::kImu, t * kMs);
  }
  bool stale = false;
  for (const auto& f : c.Evaluate(7000 * kMs).failures) stale |= f == "estimator: status 4.0 s old, needs <= 3.0 s";
  EXPECT_TRUE(stale) << Lines(c.Evaluate(7000 * kMs));
  PreflightChecker fresh{PreflightOptions()};
  fresh.OnSample(Stream::kImu, 0);
  bool no_status = false;
  for (const auto& f : fresh.Evaluate(2000 * kMs).failures) no_status |= f == "estimator: no status";
  EXPECT_TRUE(no_status);
}

TEST(Preflight, TheGnssFixMustBeRtkAndAccurateEnough) {
  auto last = [](const GnssInput& g) {
    PreflightChecker c{PreflightOptions()};
    Healthy(&c, 0, 3000);
    c.OnGnss(3000 * kMs, g);
    return c.Evaluate(3000 * kMs).failures;
  };
  EXPECT_TRUE(last({2, 0.02}).empty());
  EXPECT_EQ(last({2, 0.3}), std::vector<std::string>{"gnss fix: 0.300 m horizontal 1-sigma, needs <= 0.100 m (RTK fixed)"});
  EXPECT_EQ(last({0, 1.5}), std::vector<std::string>{"gnss fix: status 0, needs >= 2 (2: RTK)"});
  EXPECT_EQ(last({-1, -1.0}), std::vector<std::string>{"gnss fix: status -1, needs >= 2 (2: RTK)"});
  EXPECT_EQ(last({2, -1.0}), std::vector<std::string>{"gnss fix: accuracy unknown, needs <= 0.100 m"});
  PreflightChecker c{PreflightOptions()};
  Healthy(&c, 0, 3000, [](Stream s) { return s == Stream::kGnss; });
  const auto f = c.Evaluate(3000 * kMs).failures;
  ASSERT_EQ(f.size(), 2u) << Lines(c.Evaluate(3000 * kMs));
  EXPECT_EQ(f[1], "gnss fix: none received");
  // Single-point accuracy is enough where a team asks for less.
  PreflightOptions loose;
  loose.min_gnss_status = 0;
  loose.max_gnss_sigma_m = 0.0;
  PreflightChecker l(loose);
  Healthy(&l, 0, 3000);
  l.OnGnss(3000 * kMs, {0, 1.5});
  EXPECT_TRUE(l.Evaluate(3000 * kMs).ok);
}

TEST(Preflight, TheFcuMustBeLinkedOutOfFailsafeAndPassItsOwnChecks) {
  PreflightOptions o;
  o.require_fcu = true;
  auto last = [&](const FcuInput& f) {
    PreflightChecker c(o);
    Healthy(&c, 0, 3000);
    c.OnFcu(3000 * kMs, f);
    return c.Evaluate(3000 * kMs).failures;
  };
  EXPECT_TRUE(last({true, false, true, "OFFBOARD"}).empty());
  EXPECT_EQ(last({false, false, false, ""}), std::vector<std::string>{"fcu: not connected (its own status does not arrive)"});
  EXPECT_EQ(last({true, true, true, "AUTO_LOITER"}), std::vector<std::string>{"fcu: in failsafe (AUTO_LOITER)"});
  EXPECT_EQ(last({true, false, false, "MANUAL"}), std::vector<std::string>{"fcu: its own pre-flight checks fail"});
  PreflightChecker fresh(o);
  fresh.OnSample(Stream::kImu, 0);
  bool no_status = false;
  for (const auto& f : fresh.Evaluate(2000 * kMs).failures) no_status |= f == "fcu: no status";
  EXPECT_TRUE(no_status);
  // Without require_fcu nothing is asked of it.
  PreflightChecker off{PreflightOptions()};
  Healthy(&off, 0, 3000);
  off.OnFcu(3000 * kMs, {false, true, false, ""});
  EXPECT_TRUE(off.Evaluate(3000 * kMs).ok);
}

TEST(Preflight, OptionsNameTheBadField) {
  PreflightOptions o;
  EXPECT_EQ(o.Validate(), "");
  o.min_rate_hz[static_cast<int>(Stream::kVio)] = -1.0;
  EXPECT_EQ(o.Validate(), "min_vio_hz: expected [0, 10000] Hz");
  o = PreflightOptions();
  o.window_s = 0.0;
  EXPECT_EQ(o.Validate(), "window_s: expected (0, 10] s");
  o = PreflightOptions();
  o.min_gnss_status = 3;
  EXPECT_EQ(o.Validate(), "min_gnss_status: expected -1, 0, 1 or 2 (NavSatStatus)");
  o = PreflightOptions();
  o.fcu_timeout_s = 1e9;
  EXPECT_EQ(o.Validate(), "fcu_timeout_s: expected (0, 60] s");
}

}  // namespace
}  // namespace magpie::preflight
