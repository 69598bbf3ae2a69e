// PX4's IMU (SensorCombined) in magpie's frames and clock: every axis FRD -> FLU, the clock
// offset from the smallest arrival delay, and each bad sample rejected with its reason.
#include "magpie/px4/sensors.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace magpie::px4 {
namespace {

SensorCombinedInput Sample(uint64_t t_us, std::array<float, 3> gyro, std::array<float, 3> accel) {
  SensorCombinedInput s;
  s.timestamp_us = t_us;
  s.gyro_rad = gyro;
  s.accelerometer_m_s2 = accel;
  s.gyro_integral_dt_us = s.accelerometer_integral_dt_us = 5000;
  return s;
}

TEST(Px4Sensors, EachAxisOfTheImuGoesFromFrdToFlu) {
  const Px4Clock synced(Px4Clock::Mode::kSynced);
  std::string why;
  // Forward, right, down -> forward, left, up: x kept, y and z negated; a level vehicle at rest
  // measures -g along FRD z, +g along FLU z.
  const auto s = MapSensorCombined(Sample(1'000'000, {0.1f, 0.2f, 0.3f}, {1.0f, 2.0f, -9.81f}), 1'000'000'000, synced, &why);
  ASSERT_TRUE(s) << why;
  EXPECT_EQ(s->stamp_ns, 1'000'000'000);
  EXPECT_NEAR(s->gyro_B_radps.x(), 0.1, 1e-6);
  EXPECT_NEAR(s->gyro_B_radps.y(), -0.2, 1e-6);
  EXPECT_NEAR(s->gyro_B_radps.z(), -0.3, 1e-6);
  EXPECT_NEAR(s->accel_B_mps2.x(), 1.0, 1e-6);
  EXPECT_NEAR(s->accel_B_mps2.y(), -2.0, 1e-6);
  EXPECT_NEAR(s->accel_B_mps2.z(), 9.81, 1e-5);
  EXPECT_FALSE(s->clipping);
}

TEST(Px4Sensors, TheClockOffsetIsTheSmallestDelayOverTheWindow) {
  Px4Clock c(Px4Clock::Mode::kEstimate, 2.0);
  EXPECT_FALSE(c.ToLocal(0)) << "nothing before the first message";
  // PX4's clock runs 100 s ahead of the container's; delays 3, 1.2, 5 ms.
  c.Observe(10'003'000'000, 110'000'000);  // arrival at 10.003 s of a sample PX4 stamped 110 s
  EXPECT_EQ(*c.ToLocal(110'000'000), 10'003'000'000);
  c.Observe(10'501'200'000, 110'500'000);
  c.Observe(11'005'000'000, 111'000'000);
  EXPECT_EQ(*c.ToLocal(111'000'000), 11'001'200'000) << "the 1.2 ms delay is the smallest";
  // 2 s later the 1.2 ms sample has left the window: the next smallest in it counts.
  c.Observe(12'504'000'000, 112'500'000);
  c.Observe(13'002'000'000, 113'000'000);
  EXPECT_EQ(*c.ToLocal(113'000'000), 13'002'000'000);
  // Synced: PX4's time is the container's.
  EXPECT_EQ(*Px4Clock(Px4Clock::Mode::kSynced).ToLocal(42), 42'000);
}

TEST(Px4Sensors, BadSamplesAreRejectedWithTheirReason) {
  const Px4Clock synced(Px4Clock::Mode::kSynced);
  std::string why;
  SensorCombinedInput s = Sample(1'000'000, {0, 0, 0}, {0, 0, -9.8f});
  s.accelerometer_timestamp_relative_us = kRelativeTimestampInvalid;
  EXPECT_FALSE(MapSensorCombined(s, 1'000'000'000, synced, &why));
  EXPECT_EQ(why, "accelerometer flagged invalid");
  EXPECT_FALSE(MapSensorCombined(Sample(1'000'000, {NAN, 0, 0}, {0, 0, -9.8f}), 1'000'000'000, synced, &why));
  EXPECT_EQ(why, "a value is not finite");
  EXPECT_FALSE(MapSensorCombined(Sample(1'000'000, {0, 0, 0}, {0, 0, 1e6f}), 1'000'000'000, synced, &why));
  EXPECT_EQ(why, "a value beyond the sensor's range");
  EXPECT_FALSE(MapSensorCombined(Sample(1'000'000, {0, 0, 0}, {0, 0, -9.8f}), 2'000'000'000, synced, &why));
  EXPECT_EQ(why, "its time is more than 0.5 s from the arrival");
  EXPECT_FALSE(MapSensorCombined(Sample(1'000'000, {0, 0, 0}, {0, 0, -9.8f}), 1'000'000'000,
                                 Px4Clock(Px4Clock::Mode::kEstimate), &why));
  EXPECT_EQ(why, "PX4's clock not known yet");
  s = Sample(1'000'000, {0, 0, 0}, {0, 0, -9.8f});
  s.accelerometer_clipping = 4;
  const auto clipped = MapSensorCombined(s, 1'000'000'000, synced, &why);
  ASSERT_TRUE(clipped);
  EXPECT_TRUE(clipped->clipping) << "kept, flagged";
}

}  // namespace
}  // namespace magpie::px4
