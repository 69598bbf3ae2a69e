#include "magpie/sim/sensors.hpp"

#include <cmath>

#include <gtest/gtest.h>

#include "magpie/sim/battery.hpp"
#include "magpie/sim/wind.hpp"

namespace magpie::sim {
namespace {

constexpr int64_t kStepNs = 2'500'000;  // 400 Hz world

struct Stats {
  double sum = 0, sum_sq = 0;
  int n = 0;
  void Add(double x) {
    sum += x;
    sum_sq += x * x;
    ++n;
  }
  double mean() const { return sum / n; }
  double std() const { return std::sqrt(std::max(0.0, sum_sq / n - mean() * mean())); }
};

VehicleTruth Hovering(int64_t t) {
  VehicleTruth truth;
  truth.stamp_ns = t;
  truth.p_WB = Eigen::Vector3d(10, 20, 5);
  return truth;
}

TEST(Imu, RateLatencyAndWhiteNoise) {
  ImuOptions opt;
  opt.accel_bias_random_walk = opt.gyro_bias_random_walk = 0.0;
  ImuModel imu(opt, 11);
  std::vector<ImuSample> out;
  for (int64_t t = 0; t < 20'000'000'000; t += kStepNs) {
    imu.Update(Hovering(t));
    imu.Pop(t, &out);
  }
  ASSERT_NEAR(static_cast<double>(out.size()), 200.0 * 20.0, 1.0);
  Stats ax, gz;
  for (size_t i = 0; i < out.size(); ++i) {
    EXPECT_EQ(out[i].deliver_ns - out[i].stamp_ns, 2'000'000);
    if (i > 0) {
      EXPECT_EQ(out[i].stamp_ns - out[i - 1].stamp_ns, 5'000'000);
    }
    ax.Add(out[i].accel_B_mps2.x());
    gz.Add(out[i].gyro_B_radps.z());
  }
  EXPECT_NEAR(ax.std(), opt.accel_noise_density * std::sqrt(200.0), 0.03 * ax.std());
  EXPECT_NEAR(gz.std(), opt.gyro_noise_density * std::sqrt(200.0), 0.03 * gz.std());
  // Constant bias, as drawn (4 sigma of the mean of 4000 samples).
  EXPECT_NEAR(ax.mean(), imu.accel_bias().x(), 4.0 * ax.std() / std::sqrt(4000.0));
  EXPECT_NEAR(gz.mean(), imu.gyro_bias().z(), 4.0 * gz.std() / std::sqrt(4000.0));
}

TEST(Imu, BiasRandomWalkGrowsWithSqrtTime) {
  ImuOptions opt;
  opt.accel_bias_initial_std = opt.gyro_bias_initial_std = 0.0;
  opt.gyro_bias_random_walk = 1e-3;
  Stats bias;
  const double t_end_s = 25.0;
  for (uint64_t seed = 0; seed < 400; ++seed) {
    ImuModel imu(opt, seed);
    for (int64_t t = 0; t < static_cast<int64_t>(t_end_s * 1e9); t += 5'000'000) {
      imu.Update(Hovering(t));
    }
    bias.Add(imu.gyro_bias().x());
  }
  EXPECT_NEAR(bias.std(), 1e-3 * std::sqrt(t_end_s), 0.1 * 1e-3 * std::sqrt(t_end_s));
}

// A touchdown stops the vehicle within one physics step and snaps its attitude level: an
// integrating IMU reports that delta-v and delta-angle, so an estimator integrating the samples
// ends at rest and level, as the vehicle is.
TEST(Imu, ReportsTheDeltaVelocityAndAngleOfAnInstantStop) {
  ImuOptions opt;
  opt.accel_noise_density = opt.gyro_noise_density = 0.0;
  opt.accel_bias_initial_std = opt.gyro_bias_initial_std = 0.0;
  opt.accel_bias_random_walk = opt.gyro_bias_random_walk = 0.0;
  ImuModel imu(opt, 3);
  std::vector<ImuSample> out;
  const Eigen::Quaterniond tilted(Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitX()));
  for (int64_t t = 0; t <= 1'000'000'000; t += kStepNs) {
    VehicleTruth truth = Hovering(t);
    const bool descending = t < 500'000'000;  // then stopped dead, level
    truth.v_WB_W = descending ? Eigen::Vector3d(0, 0, -0.4) : Eigen::Vector3d::Zero();
    truth.q_WB = descending ? tilted : Eigen::Quaterniond::Identity();
    truth.specific_force_B = truth.q_WB.conjugate() * Eigen::Vector3d(0, 0, 9.80665);
    imu.Update(truth);
    imu.Pop(t + 1'000'000'000, &out);
  }
  ASSERT_GT(out.size(), 100u);
  double dv_up = 0.0, droll = 0.0;
  for (size_t i = 1; i < out.size(); ++i) {
    const double dt = 1e-9 * static_cast<double>(out[i].stamp_ns - out[i - 1].stamp_ns);
    dv_up += (out[i].accel_B_mps2.z() - 9.80665) * dt;  // nearly level: B z ~ W z
    droll += out[i].gyro_B_radps.x() * dt;
  }
  // -0.4 m/s -> 0; while tilted, B z sees g cos(0.05) for 0.5 s.
  EXPECT_NEAR(dv_up, 0.4 - 0.5 * 9.80665 * (1.0 - std::cos(0.05)), 1e-3);
  EXPECT_NEAR(droll, -0.05, 1e-6);  // 0.05 rad -> level
  // The stop is inside one sample: below the default range, so nothing saturates.
  double peak = 0.0;
  for (const auto& s : out) peak = std::max(peak, s.accel_B_mps2.norm());
  EXPECT_NEAR(peak, 0.4 / 0.005 + 9.80665, 0.5);
}

TEST(Magnetometer, MeasuresEarthFieldInBody) {
  MagnetometerOptions opt;
  opt.noise_std_t = 0.0;
  opt.hard_iron_std_t = 0.0;
  MagnetometerModel mag(opt, 1);
  VehicleTruth truth = Hovering(0);
  truth.q_WB = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()));
  mag.Update(truth);
  std::vector<MagnetometerSample> out;
  mag.Pop(1'000'000'000, &out);
  ASSERT_EQ(out.size(), 1u);
  const Eigen::Vector3d b = out[0].field_B_t;
  EXPECT_NEAR(b.norm(), opt.field_intensity_t, 1e-12);
  // Facing north (yaw 90 deg): body x points north, so the north component appears on +x and
  // the field dips down (negative z).
  const double horizontal = opt.field_intensity_t * std::cos(opt.inclination_rad);
  EXPECT_NEAR(b.x(), horizontal * std::cos(opt.declination_rad), 1e-12);
  EXPECT_NEAR(b.y(), -horizontal * std::sin(opt.declination_rad), 1e-12);
  EXPECT_LT(b.z(), 0.0);
  EXPECT_EQ(out[0].deliver_ns, 5'000'000);
}

TEST(Magnetometer, NoiseStatistics) {
  MagnetometerOptions opt;
  MagnetometerModel mag(opt, 3);
  std::vector<MagnetometerSample> out;
  for (int64_t t = 0; t < 40'000'000'000; t += kStepNs) {
    mag.Update(Hovering(t));
    mag.Pop(t, &out);
  }
  ASSERT_NEAR(static_cast<double>(out.size()), 50.0 * 40.0, 1.0);
  Stats y;
  for (const auto& s : out) y.Add(s.field_B_t.y());
  EXPECT_NEAR(y.std(), opt.noise_std_t, 0.05 * opt.noise_std_t);
}

TEST(Vio, OdometryFrameStartsAtStartPoseAndReportsBodyVelocity) {
  VioOptions opt;
  opt.position_noise_std_m = opt.attitude_noise_std_rad = 0.0;
  opt.velocity_noise_std_mps = opt.rate_noise_std_radps = 0.0;
  opt.position_random_walk = opt.vertical_random_walk = opt.yaw_random_walk = 0.0;
  VehicleTruth start = Hovering(0);
  start.q_WB = Eigen::Quaterniond(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()));
  VioModel vio(opt, start, 5);
  VehicleTruth now = start;
  now.stamp_ns = 1'000'000'000;
  now.p_WB += Eigen::Vector3d(1.0, 0.0, 2.0);
  now.v_WB_W = Eigen::Vector3d(1.0, 0.0, 0.0);
  vio.Update(now);
  std::vector<VioSample> out;
  vio.Pop(now.stamp_ns + 59'000'000, &out);
  EXPECT_TRUE(out.empty());  // 60 ms latency
  vio.Pop(now.stamp_ns + 60'000'000, &out);
  ASSERT_EQ(out.size(), 1u);
  const Eigen::Vector3d expected_p =
      Eigen::AngleAxisd(-0.5, Eigen::Vector3d::UnitZ()) * Eigen::Vector3d(1.0, 0.0, 2.0);
  EXPECT_LT((out[0].p_OB - expected_p).norm(), 1e-12);
  EXPECT_LT(out[0].q_OB.angularDistance(Eigen::Quaterniond::Identity()), 1e-9);
  EXPECT_NEAR(out[0].v_OB_B.x(), std::cos(0.5), 1e-12);  // body velocity
  EXPECT_NEAR(out[0].v_OB_B.y(), -std::sin(0.5), 1e-12);
}

TEST(Vio, RateAndDriftStatistics) {
  VioOptions opt;
  Stats drift_x, drift_yaw;
  int samples = 0;
  const int64_t t_end = 30'000'000'000;
  for (uint64_t seed = 0; seed < 200; ++seed) {
    VioModel vio(opt, Hovering(0), seed);
    std::vector<VioSample> out;
    for (int64_t t = 0; t <= t_end; t += kStepNs) vio.Update(Hovering(t));
    vio.Pop(t_end + 1'000'000'000, &out);
    if (seed == 0) samples = static_cast<int>(out.size());
    drift_x.Add(vio.p_WO().x() - 10.0);
    drift_yaw.Add(vio.yaw_WO_rad());
  }
  EXPECT_EQ(samples, 601);  // 20 Hz over 30 s, both ends included
  EXPECT_NEAR(drift_x.std(), opt.position_random_walk * std::sqrt(30.0),
              0.15 * opt.position_random_walk * std::sqrt(30.0));
  EXPECT_NEAR(drift_yaw.std(), opt.yaw_random_walk * std::sqrt(30.0),
              0.15 * opt.yaw_random_walk * std::sqrt(30.0));
}

TEST(Vio, OutageStopsSamples) {
  VioModel vio(VioOptions(), Hovering(0), 1);
  vio.SetOutage(true);
  std::vector<VioSample> out;
  for (int64_t t = 0; t < 2'000'000'000; t += kStepNs) vio.Update(Hovering(t));
  vio.Pop(10'000'000'000, &out);
  EXPECT_TRUE(out.empty());
  vio.SetOutage(false);
  for (int64_t t = 2'000'000'000; t < 3'000'000'000; t += kStepNs) vio.Update(Hovering(t));
  vio.Pop(10'000'000'000, &out);
  EXPECT_EQ(out.size(), 20u);
}

TEST(Vio, DivergenceMakesThePositionRunAway) {
  VioOptions opt;
  int ran_away = 0;
  for (uint64_t seed = 0; seed < 50; ++seed) {
    VioModel vio(opt, Hovering(0), seed);
    vio.SetDivergence(true);
    std::vector<VioSample> out;
    for (int64_t t = 0; t <= 10'000'000'000; t += kStepNs) vio.Update(Hovering(t));
    vio.Pop(20'000'000'000, &out);
    ASSERT_FALSE(out.empty());
    // Hovering: a healthy VIO reports ~zero velocity and position near its start.
    if (out.back().p_OB.norm() > 1.0 && out.back().v_OB_B.norm() > 0.3) ++ran_away;
    vio.SetDivergence(false);
    EXPECT_EQ(vio.divergence_velocity_W().norm(), 0.0);
  }
  EXPECT_GE(ran_away, 40);  // 0.5 m/s/sqrt(s) for 10 s: ~1.6 m/s velocity error per axis
}

TEST(Vio, DriftGrowsWithAltitude) {
  VioOptions opt;
  opt.drift_altitude_scale_m = 10.0;
  Stats low, high;
  for (uint64_t seed = 0; seed < 300; ++seed) {
    VehicleTruth ground = Hovering(0);
    ground.p_WB.z() = 0.0;
    VehicleTruth up = Hovering(0);
    up.p_WB.z() = 10.0;
    VioModel a(opt, ground, seed), b(opt, up, seed + 1000);
    for (int64_t t = 0; t <= 20'000'000'000; t += 50'000'000) {
      ground.stamp_ns = up.stamp_ns = t;
      a.Update(ground);
      b.Update(up);
    }
    low.Add(a.p_WO().x() - 10.0);
    high.Add(b.p_WO().x() - 10.0);
  }
  EXPECT_NEAR(high.std() / low.std(), 2.0, 0.3);  // x (1 + 10 m / 10 m)
}

const common::LocalEnuFrame kEnu({24.4175, 54.4390, 10.0});

TEST(Gps, FixAndFloatNoiseMatchOptions) {
  GpsOptions opt;
  opt.correlated_fraction = 0.0;
  GpsModel gps(opt, kEnu, 9);
  std::vector<GpsSample> out;
  Stats fix_e, fix_u, float_n;
  int64_t t = 0;
  for (; t < 200'000'000'000; t += kStepNs) gps.Update(Hovering(t));
  gps.Pop(t + 1'000'000'000, &out);
  ASSERT_NEAR(static_cast<double>(out.size()), 2000.0, 1.0);  // 10 Hz
  gps.SetMode(GpsFixMode::kFloat);
  for (; t < 400'000'000'000; t += kStepNs) gps.Update(Hovering(t));
  gps.Pop(t + 1'000'000'000, &out);
  const Eigen::Vector3d antenna = Hovering(0).p_WB + opt.antenna_offset_B_m;
  for (const auto& s : out) {
    const Eigen::Vector3d err = kEnu.GeodeticToEnu(s.position) - antenna;
    EXPECT_LT((kEnu.GeodeticToEnu(s.position) - s.p_W_m).norm(), 1e-6);
    const double latency = (s.deliver_ns - s.stamp_ns) * 1e-9;
    EXPECT_GE(latency, 0.15 - 1e-9);
    EXPECT_LE(latency, 0.17 + 1e-9);
    if (s.mode == GpsFixMode::kFix) {
      fix_e.Add(err.x());
      fix_u.Add(err.z());
      EXPECT_EQ(NavSatStatusOf(s.mode), 2);
    } else {
      float_n.Add(err.y());
    }
  }
  EXPECT_NEAR(fix_e.std(), 0.02, 0.002);
  EXPECT_NEAR(fix_u.std(), 0.04, 0.004);
  EXPECT_NEAR(float_n.std(), 0.3, 0.03);
  EXPECT_NEAR(fix_e.mean(), 0.0, 0.002);
}

TEST(Gps, OutageAndMultipathJump) {
  GpsOptions opt;
  opt.fix_horizontal_std_m = opt.fix_vertical_std_m = 0.0;
  opt.latency_jitter_s = 0.0;
  GpsModel gps(opt, kEnu, 2);
  std::vector<GpsSample> out;
  gps.SetMode(GpsFixMode::kNoFix);
  for (int64_t t = 0; t < 1'000'000'000; t += kStepNs) gps.Update(Hovering(t));
  gps.Pop(5'000'000'000, &out);
  EXPECT_TRUE(out.empty());
  gps.SetMode(GpsFixMode::kFix);
  gps.InjectJump(Eigen::Vector3d(1.5, 0.0, 0.0), 0.5, 1'000'000'000);
  for (int64_t t = 1'000'000'000; t < 2'000'000'000; t += kStepNs) gps.Update(Hovering(t));
  gps.Pop(5'000'000'000, &out);
  ASSERT_EQ(out.size(), 10u);
  const Eigen::Vector3d antenna = Hovering(0).p_WB + opt.antenna_offset_B_m;
  for (const auto& s : out) {
    const double expected_jump = s.stamp_ns < 1'500'000'000 ? 1.5 : 0.0;
    EXPECT_NEAR(s.p_W_m.x() - antenna.x(), expected_jump, 1e-9);
  }
}

TEST(Gps, RefixGoesThroughFloatAfterAnOutage) {
  GpsOptions opt;
  opt.refix_time_s = 5.0;
  GpsModel gps(opt, kEnu, 4);
  std::vector<GpsSample> out;
  int64_t t = 0;
  for (; t < 2'000'000'000; t += kStepNs) gps.Update(Hovering(t));  // fix
  gps.SetMode(GpsFixMode::kNoFix);
  for (; t < 4'000'000'000; t += kStepNs) gps.Update(Hovering(t));  // outage
  gps.SetMode(GpsFixMode::kFix);
  for (; t < 12'000'000'000; t += kStepNs) gps.Update(Hovering(t));
  gps.Pop(20'000'000'000, &out);
  int fix_before = 0, float_after = 0, fix_after = 0;
  for (const auto& s : out) {
    const double ts = s.stamp_ns * 1e-9;
    EXPECT_FALSE(ts >= 2.0 && ts < 4.0) << "sample during the outage at " << ts;
    if (ts < 2.0) fix_before += s.mode == GpsFixMode::kFix;
    if (ts >= 4.0 && ts < 9.0 - 1e-9) {
      EXPECT_EQ(s.mode, GpsFixMode::kFloat) << ts;
      ++float_after;
    }
    if (ts >= 9.0) fix_after += s.mode == GpsFixMode::kFix;
  }
  EXPECT_EQ(fix_before, 20);
  EXPECT_EQ(float_after, 50);
  EXPECT_EQ(fix_after, 30);
}

TEST(Battery, SagsUnderLoadAndDischarges) {
  BatteryOptions opt;
  Battery battery(opt);
  EXPECT_NEAR(battery.voltage_v(), 6 * 4.2, 1e-9);
  battery.Step(0.01, 460.0);  // hover
  const double loaded = battery.voltage_v();
  EXPECT_NEAR(battery.current_a() * loaded, 500.0, 0.1);  // P = V I with avionics
  EXPECT_LT(loaded, 25.2 - 0.5);
  // Hover until low voltage: a 5 Ah 6S pack lasts roughly 10-15 minutes at 500 W.
  double t = 0.01;
  while (!battery.low() && t < 3600.0) {
    battery.Step(0.1, 460.0);
    t += 0.1;
  }
  EXPECT_GT(t, 8 * 60.0);
  EXPECT_LT(t, 16 * 60.0);
  EXPECT_FALSE(battery.depleted());
  // Resting recovers the voltage (sag is load dependent).
  const double before = battery.voltage_v();
  for (int i = 0; i < 600; ++i) battery.Step(0.5, 0.0);
  EXPECT_GT(battery.voltage_v(), before + 0.5);
  while (!battery.depleted() && t < 7200.0) {
    battery.Step(0.1, 460.0);
    t += 0.1;
  }
  EXPECT_TRUE(battery.depleted());
  BatteryOptions bad;
  bad.cells = 0;
  EXPECT_NE(bad.Validate().find("cells"), std::string::npos);
}

TEST(BatterySensor, ReportsStateAtRate) {
  Battery battery(BatteryOptions{});
  BatterySensorModel sensor(BatterySensorOptions{}, 4);
  std::vector<BatterySample> out;
  for (int64_t t = 0; t < 10'000'000'000; t += kStepNs) {
    battery.Step(0.0025, 400.0);
    sensor.Update(t, battery);
    sensor.Pop(t, &out);
  }
  EXPECT_NEAR(static_cast<double>(out.size()), 100.0, 1.0);
  EXPECT_NEAR(out.back().voltage_v, battery.voltage_v(), 0.1);
  EXPECT_LT(out.back().percentage, 1.0);
  EXPECT_FALSE(out.back().low_voltage);
}

TEST(Wind, GustStatisticsMatchOrnsteinUhlenbeck) {
  WindOptions opt;
  opt.mean_mps = Eigen::Vector3d(2.0, 0.0, 0.0);
  opt.gust_std_mps = 0.5;
  opt.gust_tau_s = 2.0;
  WindModel wind(opt, 8);
  const double dt = 0.01;
  Stats x, z;
  std::vector<double> series;
  for (int i = 0; i < 400000; ++i) {  // 4000 s = 2000 tau
    wind.Step(dt);
    x.Add(wind.wind_W_mps().x());
    z.Add(wind.wind_W_mps().z());
    series.push_back(wind.gust_W_mps().x());
  }
  EXPECT_NEAR(x.mean(), 2.0, 0.05);
  EXPECT_NEAR(x.std(), 0.5, 0.05);
  EXPECT_NEAR(z.std(), 0.15, 0.015);
  // Autocorrelation at lag tau is 1/e.
  const int lag = 200;
  double c0 = 0, c1 = 0;
  for (size_t i = 0; i + lag < series.size(); ++i) {
    c0 += series[i] * series[i];
    c1 += series[i] * series[i + lag];
  }
  EXPECT_NEAR(c1 / c0, std::exp(-1.0), 0.06);
  WindOptions bad;
  bad.gust_tau_s = 0.0;
  EXPECT_NE(bad.Validate().find("gust_tau_s"), std::string::npos);
}

TEST(SensorSuite, ValidateNamesSensorAndField) {
  SensorSuiteOptions opt;
  EXPECT_TRUE(opt.Validate().empty());
  opt.gps.rate_hz = 0.0;
  EXPECT_EQ(opt.Validate().rfind("gps.rate_hz", 0), 0u) << opt.Validate();
  opt = SensorSuiteOptions();
  opt.imu.accel_noise_density = std::nan("");
  EXPECT_EQ(opt.Validate().rfind("imu.accel_noise_density", 0), 0u) << opt.Validate();
}

}  // namespace
}  // namespace magpie::sim
