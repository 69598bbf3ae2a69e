#include "magpie/state_estimation/estimator.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "synthetic.hpp"

namespace magpie::estimation {
namespace {

using synth::Event;
using synth::Faults;
using synth::Generate;
using synth::RunEvents;
using synth::Sample;
using synth::SensorConfig;
using synth::ToNs;
using synth::Trajectory;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

EstimatorOptions TestOptions() {
  EstimatorOptions o;
  o.accel_noise_density = 0.005;  // generator: 0.02 per sample at 200 Hz = 0.0014/sqrt(Hz)
  o.gyro_noise_density = 5e-4;
  o.vio_position_drift = 0.01;
  return o;
}

double PositionSigma(const Estimate& e) {
  return std::sqrt(e.pose_covariance.topLeftCorner<3, 3>().trace());
}

TEST(EstimatorOptions, DefaultsAreValidAndBadFieldIsNamed) {
  EstimatorOptions o;
  EXPECT_TRUE(o.IsValid()) << o.Validate();
  o.gnss_gate_chi2 = -1.0;
  EXPECT_NE(o.Validate().find("gnss_gate_chi2"), std::string::npos) << o.Validate();
  o = EstimatorOptions();
  o.p_BA = Eigen::Vector3d(0.0, 10.0, 0.0);
  EXPECT_NE(o.Validate().find("p_BA[1]"), std::string::npos) << o.Validate();
  o = EstimatorOptions();
  o.buffer_duration_s = kNaN;
  EXPECT_NE(o.Validate().find("buffer_duration_s"), std::string::npos);
  EXPECT_THROW(Estimator{o}, std::invalid_argument);
}

TEST(Estimator, NoOutputBeforeFirstFixAndMagnetometer) {
  const Trajectory traj = synth::Static(Eigen::Vector3d(3, 4, 1), 0.7);
  SensorConfig c;
  c.duration_s = 3.0;
  Estimator est(TestOptions());
  int outputs = 0;
  for (const Event& e : Generate(traj, c)) {
    if (e.kind == 0) {
      const auto out = est.AddImu(e.imu);
      if (out) ++outputs;
      if (!est.initialised()) {
        EXPECT_FALSE(out.has_value());
        EXPECT_EQ(est.health(), Health::kNotInitialised);
      }
    }
    if (e.kind == 3) est.AddMag(e.mag);  // no GNSS fed at all
  }
  EXPECT_EQ(outputs, 0);
  EXPECT_FALSE(est.GetEstimate().has_value());
  EXPECT_EQ(est.health(), Health::kNotInitialised);
}

TEST(Estimator, InitialisesFromFixMagnetometerAndGravity) {
  const double yaw = 2.0;
  const Trajectory traj = synth::Static(Eigen::Vector3d(3, 4, 1), yaw);
  SensorConfig c;
  c.duration_s = 2.0;
  c.gnss_delay_min_s = c.gnss_delay_max_s = 0.15;
  Estimator est(TestOptions());
  const std::vector<Sample> out = RunEvents(&est, Generate(traj, c), traj);
  ASSERT_FALSE(out.empty());
  // First output only once the first (delayed) fix has arrived.
  EXPECT_GE(out.front().t, 0.1 + 0.15 - 1e-9);
  EXPECT_LT(out.front().Error(), 0.1);
  EXPECT_LT(synth::YawError(out.front().est.q_WB, traj.q_WB(0)), 0.05);
}

TEST(Estimator, StaticConvergesAndStays) {
  const Trajectory traj = synth::Static(Eigen::Vector3d(10, -5, 2), 0.4);
  SensorConfig c;
  c.duration_s = 60.0;
  c.gnss_delay_min_s = 0.1;
  c.gnss_delay_max_s = 0.2;
  EstimatorOptions o = TestOptions();
  o.mag_update_enabled = true;  // at rest yaw is observable through the magnetometer only
  Estimator est(o);
  const std::vector<Sample> out = RunEvents(&est, Generate(traj, c), traj);
  ASSERT_GT(out.size(), 10000u);
  double max_late = 0.0;
  for (const Sample& s : out) {
    if (s.t > 20.0) max_late = std::max(max_late, s.Error());
    ASSERT_TRUE(s.est.p_WB.allFinite());
  }
  EXPECT_LT(max_late, 0.03);
  const Estimate& last = out.back().est;
  EXPECT_LT(last.v_WB_W.norm(), 0.02);
  EXPECT_LT(synth::YawError(last.q_WB, traj.q_WB(60)), 0.02);
  EXPECT_EQ(last.health, Health::kNominal);
  // Gyro bias observable at rest; roll/pitch-coupled accel bias z component too.
  EXPECT_LT((last.gyro_bias_B - c.gyro_bias).norm(), 1e-3);
  EXPECT_NEAR(last.accel_bias_B.z(), c.accel_bias.z(), 0.02);
}

TEST(Estimator, ConstantVelocityIsUnbiased) {
  const Eigen::Vector3d v(2.0, 1.0, 0.0);
  const Trajectory traj = synth::ConstantVelocity(Eigen::Vector3d(0, 0, 5), v, 0.3, 5.0);
  SensorConfig c;
  c.duration_s = 40.0;
  c.gnss_delay_min_s = 0.1;
  c.gnss_delay_max_s = 0.2;
  Estimator est(TestOptions());
  const std::vector<Sample> out = RunEvents(&est, Generate(traj, c), traj);
  Eigen::Vector3d mean_p = Eigen::Vector3d::Zero();
  Eigen::Vector3d mean_v = Eigen::Vector3d::Zero();
  double sq = 0.0;
  int n = 0;
  for (const Sample& s : out) {
    if (s.t < 10.0) continue;
    mean_p += s.est.p_WB - s.p_true;
    mean_v += s.est.v_WB_W - s.v_true;
    sq += (s.est.p_WB - s.p_true).squaredNorm();
    ++n;
  }
  ASSERT_GT(n, 1000);
  mean_p /= n;
  mean_v /= n;
  EXPECT_LT(mean_p.norm(), 0.01) << mean_p.transpose();
  EXPECT_LT(mean_v.norm(), 0.01) << mean_v.transpose();
  EXPECT_LT(std::sqrt(sq / n), 0.02);
}

TEST(Estimator, DelayedOutOfOrderGnssMatchesUndelayed) {
  const Trajectory traj = synth::Circle(Eigen::Vector3d(0, 0, 5), 10.0, 0.3, 3.0);
  SensorConfig c;
  c.duration_s = 30.0;
  c.vio_delay_s = 0.05;
  const std::vector<Event> prompt = Generate(traj, c);
  c.gnss_delay_min_s = 0.1;
  c.gnss_delay_max_s = 0.2;  // 10 Hz fixes with 100 ms spread: some arrive out of order
  const std::vector<Event> late = Generate(traj, c);
  // Both runs draw the same noise (same seed, same draw order); only delivery times differ.
  // Once every sample up to stamp s has arrived (s = now - 0.3 s), the buffered state at s must
  // be the same in both runs.
  const int64_t lag = ToNs(0.3);
  auto history = [&](const std::vector<Event>& events, Estimator* est) {
    std::map<int64_t, Estimate> h;
    RunEvents(est, events, traj, [&](int64_t now) {
      if (const auto e = est->EstimateAt(now - lag)) h[now - lag] = *e;
    });
    return h;
  };
  Estimator a(TestOptions());
  Estimator b(TestOptions());
  const std::map<int64_t, Estimate> ha = history(prompt, &a);
  const std::map<int64_t, Estimate> hb = history(late, &b);
  EXPECT_GT(b.counters().repropagations, 200u);
  EXPECT_EQ(b.counters().Rejected(Input::kGnss, RejectReason::kGated),
            a.counters().Rejected(Input::kGnss, RejectReason::kGated));
  EXPECT_EQ(b.counters().Rejected(Input::kGnss, RejectReason::kTooOld), 0u);
  int compared = 0;
  double max_dp = 0.0;
  double max_dyaw = 0.0;
  for (const auto& [stamp, ea] : ha) {
    const auto it = hb.find(stamp);
    if (it == hb.end()) continue;
    max_dp = std::max(max_dp, (it->second.p_WB - ea.p_WB).norm());
    max_dyaw = std::max(max_dyaw, synth::YawError(it->second.q_WB, ea.q_WB));
    ++compared;
  }
  // Same samples, same fusion order (by stamp, then kind): the same result to rounding.
  EXPECT_GT(compared, 5000);
  EXPECT_LT(max_dp, 1e-6);
  EXPECT_LT(max_dyaw, 1e-6);
  // And the real-time output of the late run (missing <= 0.2 s of fixes) stays close.
  EXPECT_LT((a.GetEstimate()->p_WB - b.GetEstimate()->p_WB).norm(), 0.05);
}

TEST(Estimator, GatingRejectsFiveMetreMultipathJump) {
  const Trajectory traj = synth::Circle(Eigen::Vector3d(0, 0, 5), 10.0, 0.3, 3.0);
  SensorConfig c;
  c.duration_s = 30.0;
  c.gnss_delay_min_s = 0.1;
  c.gnss_delay_max_s = 0.2;
  Faults f;
  f.gnss = [](double t, GnssSample* g) {
    if (t > 15.0 && t < 17.0) g->p_WA += Eigen::Vector3d(5.0, 0.0, 0.0);  // 2 s of multipath
    return true;
  };
  Estimator clean(TestOptions());
  Estimator faulty(TestOptions());
  const std::vector<Sample> rc = RunEvents(&clean, Generate(traj, c), traj);
  const std::vector<Sample> rf = RunEvents(&faulty, Generate(traj, c, f), traj);
  ASSERT_EQ(rc.size(), rf.size());
  double max_err = 0.0;
  for (size_t i = 0; i < rf.size(); ++i) {
    if (rf[i].t > 14.0 && rf[i].t < 20.0) max_err = std::max(max_err, rf[i].Error());
  }
  EXPECT_LT(max_err, 0.05);
  EXPECT_GE(faulty.counters().Rejected(Input::kGnss, RejectReason::kGated), 19u);
  EXPECT_EQ(faulty.counters().gnss_recoveries, 0u);
  EXPECT_EQ(rf.back().est.health, Health::kNominal);
}

TEST(Estimator, PersistentGnssOffsetIsFollowedAfterRecoveryTime) {
  // VIO says the vehicle did not move, GNSS says it jumped 3 m and stays there (for instance a
  // re-converged RTK solution on another datum): the offset is followed once it has been
  // consistent for gnss_recovery_time_s, not before.
  const Trajectory traj = synth::Static(Eigen::Vector3d(0, 0, 2), 0.0);
  SensorConfig c;
  c.duration_s = 30.0;
  const Eigen::Vector3d offset(3.0, 0.0, 0.0);
  Faults f;
  f.gnss = [&](double t, GnssSample* g) {
    if (t > 10.0) g->p_WA += offset;
    return true;
  };
  EstimatorOptions o = TestOptions();
  Estimator est(o);
  const std::vector<Sample> r = RunEvents(&est, Generate(traj, c, f), traj);
  for (const Sample& s : r) {
    if (s.t > 10.0 && s.t < 10.0 + o.gnss_recovery_time_s - 0.1) {
      ASSERT_LT(s.Error(), 0.05) << "moved before the recovery time at t=" << s.t;
    }
  }
  EXPECT_EQ(est.counters().gnss_recoveries, 1u);
  EXPECT_LT((r.back().est.p_WB - (r.back().p_true + offset)).norm(), 0.05);
  EXPECT_EQ(r.back().est.health, Health::kNominal);  // VIO frame re-learnt around the new fix
}

TEST(Estimator, EstimateRunningAwayAfterAShockIsRecoveredFromGnss) {
  // A 0.1 s shock the IMU reports wrongly (+40 m/s^2 east that the vehicle did not feel: a
  // clipped, ringing accelerometer at touchdown) leaves a ~4 m/s velocity error, and no VIO
  // corrects it: every fix is gated as the estimate runs away. The innovations are not constant
  // (no persistent offset) but follow a smooth curve: after gnss_recovery_time_s the estimate
  // is reset in position and velocity and follows GNSS again.
  const Trajectory traj = synth::Static(Eigen::Vector3d(0, 0, 2), 0.0);
  SensorConfig c;
  c.duration_s = 30.0;
  Faults f;
  f.imu = [](double t, ImuSample* s) {
    if (t >= 10.0 && t < 10.1) s->f_B.x() += 40.0;
  };
  f.vio = [](double t, VioSample*) { return t < 9.0; };  // VIO lost before the shock
  EstimatorOptions o = TestOptions();
  Estimator est(o);
  const std::vector<Sample> r = RunEvents(&est, Generate(traj, c, f), traj);
  EXPECT_GE(est.counters().gnss_drift_recoveries, 1u);
  EXPECT_GE(est.counters().Rejected(Input::kGnss, RejectReason::kGated), 10u);
  double late_max = 0.0;
  for (const Sample& s : r) {
    if (s.t > 10.0 + o.gnss_recovery_time_s + 3.0) late_max = std::max(late_max, s.Error());
  }
  EXPECT_LT(late_max, 0.1);
  EXPECT_EQ(r.back().est.health, Health::kVioLost);  // GNSS + IMU, not degraded
}

TEST(Estimator, ScatteringMultipathNeverTriggersRecovery) {
  // 8 s of fixes scattered 3-6 m around the truth (longer than gnss_recovery_time_s, but the
  // innovations do not agree): all gated, no recovery, the estimate does not move.
  const Trajectory traj = synth::Static(Eigen::Vector3d(0, 0, 2), 0.0);
  SensorConfig c;
  c.duration_s = 25.0;
  int k = 0;
  Faults f;
  f.gnss = [&](double t, GnssSample* g) {
    if (t > 10.0 && t < 18.0) {
      const double a = 2.4 * (k++);
      g->p_WA += (3.0 + 3.0 * ((k % 3) / 2.0)) * Eigen::Vector3d(std::cos(a), std::sin(a), 0.0);
    }
    return true;
  };
  Estimator est(TestOptions());
  const std::vector<Sample> r = RunEvents(&est, Generate(traj, c, f), traj);
  double max_err = 0.0;
  for (const Sample& s : r) {
    if (s.t > 10.0) max_err = std::max(max_err, s.Error());
  }
  EXPECT_EQ(est.counters().gnss_recoveries, 0u);
  EXPECT_GE(est.counters().Rejected(Input::kGnss, RejectReason::kGated), 79u);
  EXPECT_LT(max_err, 0.05);
  EXPECT_EQ(r.back().est.health, Health::kNominal);
}

TEST(Estimator, GnssOutageGrowsCovarianceAndRecovers) {
  const Trajectory traj = synth::Circle(Eigen::Vector3d(0, 0, 5), 10.0, 0.3, 3.0);
  SensorConfig c;
  c.duration_s = 60.0;
  c.gnss_delay_min_s = 0.1;
  c.gnss_delay_max_s = 0.2;
  Faults f;
  f.gnss = [](double t, GnssSample*) { return t < 20.0 || t > 50.0; };  // 30 s outage
  Estimator est(TestOptions());
  const std::vector<Sample> r = RunEvents(&est, Generate(traj, c, f), traj);
  double sigma_start = 0.0, sigma_end = 0.0, sigma_after = 0.0, max_err = 0.0;
  bool lost_seen = false;
  for (const Sample& s : r) {
    if (std::abs(s.t - 21.5) < 1e-3) sigma_start = PositionSigma(s.est);
    if (std::abs(s.t - 49.9) < 1e-3) sigma_end = PositionSigma(s.est);
    if (std::abs(s.t - 55.0) < 1e-3) sigma_after = PositionSigma(s.est);
    if (s.t > 21.5 && s.t < 50.0) {
      lost_seen = true;
      EXPECT_EQ(s.est.health, Health::kGnssLost) << s.t;
      max_err = std::max(max_err, s.Error());
    }
  }
  ASSERT_TRUE(lost_seen);
  EXPECT_GT(sigma_end, 3.0 * sigma_start);
  EXPECT_LT(sigma_after, 0.5 * sigma_end);
  EXPECT_LT(max_err, 1.0);
  EXPECT_EQ(r.back().est.health, Health::kNominal);
  EXPECT_LT(r.back().Error(), 0.05);
}

// A frozen process: 10 s without any sample while hovering. Integrating the last IMU sample over
// the gap would put the estimate metres off and gate every fix after it; the filter restarts
// instead and is back to centimetres within a few seconds of the samples resuming.
TEST(Estimator, LongImuGapRestartsTheFilterInsteadOfDeadReckoning) {
  const Trajectory traj = synth::Static(Eigen::Vector3d(4, 2, 6), 0.7);  // hovering
  SensorConfig c;
  c.duration_s = 40.0;
  std::vector<synth::Event> events = Generate(traj, c);
  events.erase(std::remove_if(events.begin(), events.end(),
                              [](const synth::Event& e) {
                                return e.deliver_ns >= ToNs(20.0) && e.deliver_ns < ToNs(30.0);
                              }),
               events.end());
  struct Flight {
    double worst_first_4s = 0.0, worst_after_4s = 0.0;
    uint64_t restarts = 0;
    Health last = Health::kNotInitialised;
  };
  auto fly = [&](double restart_gap_s) {
    EstimatorOptions o = TestOptions();
    o.imu_restart_gap_s = restart_gap_s;
    Estimator est(o);
    const std::vector<Sample> r = RunEvents(&est, events, traj);
    Flight f;
    for (const Sample& s : r) {
      if (s.t > 30.0 && s.t < 34.0) f.worst_first_4s = std::max(f.worst_first_4s, s.Error());
      if (s.t > 34.0) f.worst_after_4s = std::max(f.worst_after_4s, s.Error());
    }
    f.restarts = est.counters().restarts;
    f.last = r.back().est.health;
    return f;
  };
  const Flight dead = fly(60.0);  // negative control: integrates the gap
  const Flight restarted = fly(1.0);
  EXPECT_EQ(dead.restarts, 0u);
  EXPECT_EQ(restarted.restarts, 1u);
  EXPECT_EQ(restarted.last, Health::kNominal);
  EXPECT_LT(restarted.worst_after_4s, 0.1);
  EXPECT_LT(restarted.worst_first_4s, 0.5 * dead.worst_first_4s);
  const double first_4s = restarted.worst_first_4s, dead_reckoned = dead.worst_first_4s;
  std::printf("first 4 s after a 10 s gap: worst error %.3f m restarted, %.3f m dead-reckoned\n",
              first_4s, dead_reckoned);
}

TEST(Estimator, DivergentVioIsDetectedAndExcluded) {
  const Trajectory traj = synth::Circle(Eigen::Vector3d(0, 0, 5), 10.0, 0.3, 3.0);
  SensorConfig c;
  c.duration_s = 40.0;
  c.gnss_delay_min_s = 0.1;
  c.gnss_delay_max_s = 0.2;
  Faults f;
  f.vio = [](double t, VioSample* v) {  // from t = 15 s the VIO runs away at 0.5 m/s
    if (t > 15.0) v->p_OB += Eigen::Vector3d(0.5, 0.2, 0.0) * (t - 15.0);
    return true;
  };
  Estimator est(TestOptions());
  const std::vector<Sample> r = RunEvents(&est, Generate(traj, c, f), traj);
  EXPECT_GE(est.counters().vio_failures, 1u);
  double detected_at = -1.0;
  double max_err = 0.0;
  for (const Sample& s : r) {
    if (s.t > 15.0 && detected_at < 0 && s.est.health == Health::kVioLost) detected_at = s.t;
    if (s.t > 15.0) max_err = std::max(max_err, s.Error());
  }
  ASSERT_GT(detected_at, 15.0);
  EXPECT_LT(detected_at, 17.0);
  EXPECT_EQ(r.back().est.health, Health::kVioLost);  // stays excluded while diverging
  EXPECT_LT(max_err, 0.1);
}

TEST(Estimator, StaleVioIsDetectedAndConsistentVioIsReadmitted) {
  const Trajectory traj = synth::Circle(Eigen::Vector3d(0, 0, 5), 10.0, 0.3, 3.0);
  SensorConfig c;
  c.duration_s = 40.0;
  Faults f;
  f.vio = [](double t, VioSample*) { return t < 15.0 || t > 20.0; };  // 5 s without VIO
  EstimatorOptions o = TestOptions();
  Estimator est(o);
  const std::vector<Sample> r = RunEvents(&est, Generate(traj, c, f), traj);
  EXPECT_EQ(est.counters().vio_timeouts, 1u);
  EXPECT_EQ(est.counters().vio_failures, 0u);
  for (const Sample& s : r) {
    if (s.t > 15.0 + o.vio_timeout_s + 0.1 && s.t < 20.0 + o.vio_recovery_s) {
      ASSERT_EQ(s.est.health, Health::kVioLost) << s.t;
    }
  }
  EXPECT_EQ(r.back().est.health, Health::kNominal);
  EXPECT_GE(est.counters().vio_reanchors, 2u);
}

TEST(Estimator, VioRestartInNewFrameIsReanchoredAfterProbation) {
  // At t = 15 s the VIO restarts in a new frame (rigid jump of 0.4 rad and 3 m): detected as
  // inconsistent, excluded, re-anchored, and fused again after vio_recovery_s.
  const Trajectory traj = synth::Circle(Eigen::Vector3d(0, 0, 5), 10.0, 0.3, 3.0);
  SensorConfig c;
  c.duration_s = 30.0;
  c.gnss_delay_min_s = 0.1;
  c.gnss_delay_max_s = 0.2;
  const Eigen::Quaterniond q_jump(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()));
  Faults f;
  f.vio = [&](double t, VioSample* v) {
    if (t > 15.0) {
      v->p_OB = q_jump * v->p_OB + Eigen::Vector3d(3.0, -1.0, 0.2);
      v->q_OB = q_jump * v->q_OB;
    }
    return true;
  };
  EstimatorOptions o = TestOptions();
  Estimator est(o);
  const std::vector<Sample> r = RunEvents(&est, Generate(traj, c, f), traj);
  EXPECT_EQ(est.counters().vio_failures, 1u);
  EXPECT_EQ(r.back().est.health, Health::kNominal);
  double max_err = 0.0;
  bool excluded = false;
  for (const Sample& s : r) {
    if (s.t > 15.0) max_err = std::max(max_err, s.Error());
    if (s.t > 15.0 && s.t < 17.0 && s.est.health == Health::kVioLost) excluded = true;
  }
  EXPECT_TRUE(excluded);
  EXPECT_LT(max_err, 0.1);
  // The re-anchored offset matches the new frame: O' = jump * O, so yaw_WO' = yaw_WO - 0.4.
  const Estimator::VioFrame frame = est.vio_frame();
  ASSERT_TRUE(frame.anchored);
  EXPECT_NEAR(std::remainder(frame.yaw_WO_rad - (c.yaw_WO - 0.4), 2 * M_PI), 0.0, 0.01);
}

TEST(Estimator, BothLostReportsDegraded) {
  const Trajectory traj = synth::Static(Eigen::Vector3d(0, 0, 2), 0.0);
  SensorConfig c;
  c.duration_s = 20.0;
  Faults f;
  f.gnss = [](double t, GnssSample*) { return t < 10.0; };
  f.vio = [](double t, VioSample*) { return t < 10.0; };
  Estimator est(TestOptions());
  const std::vector<Sample> r = RunEvents(&est, Generate(traj, c, f), traj);
  EXPECT_EQ(r.back().est.health, Health::kDegraded);
  for (const Sample& s : r) {
    if (s.t > 5.0 && s.t < 9.9) {
      ASSERT_EQ(s.est.health, Health::kNominal) << s.t;
    }
  }
}

TEST(Estimator, AntennaLeverArmIsCompensated) {
  const Trajectory traj = synth::Circle(Eigen::Vector3d(0, 0, 5), 10.0, 0.3, 3.0);
  SensorConfig c;
  c.duration_s = 30.0;
  c.p_BA = Eigen::Vector3d(0.4, -0.2, 0.3);
  EstimatorOptions o = TestOptions();
  o.p_BA = c.p_BA;
  Estimator est(o);
  const std::vector<Sample> r = RunEvents(&est, Generate(traj, c), traj);
  double sq = 0.0;
  int n = 0;
  for (const Sample& s : r) {
    if (s.t < 8.0) continue;
    sq += (s.est.p_WB - s.p_true).squaredNorm();
    ++n;
  }
  EXPECT_LT(std::sqrt(sq / n), 0.02);
}

TEST(Estimator, OutputCovariancesAreSymmetricPositive) {
  const Trajectory traj = synth::Circle(Eigen::Vector3d(0, 0, 5), 10.0, 0.3, 3.0);
  SensorConfig c;
  c.duration_s = 10.0;
  Estimator est(TestOptions());
  RunEvents(&est, Generate(traj, c), traj);
  const Estimate e = *est.GetEstimate();
  for (const auto* m : {&e.pose_covariance, &e.twist_covariance}) {
    EXPECT_LT((*m - m->transpose()).cwiseAbs().maxCoeff(), 1e-12);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(*m);
    EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
  }
  EXPECT_NEAR(e.v_WB_B.norm(), e.v_WB_W.norm(), 1e-9);
}

// Every bad sample on every input is rejected with its reason and changes nothing.
TEST(Estimator, BadSamplesAreRejectedCountedAndNeverPropagated) {
  const Trajectory traj = synth::Circle(Eigen::Vector3d(0, 0, 5), 10.0, 0.3, 3.0);
  SensorConfig c;
  c.duration_s = 12.0;
  const std::vector<Event> events = Generate(traj, c);
  Estimator clean(TestOptions());
  Estimator dirty(TestOptions());
  RunEvents(&clean, events, traj);

  const double kInf = std::numeric_limits<double>::infinity();
  int64_t last_imu = 0;
  int injected = 0;
  for (const Event& e : events) {
    switch (e.kind) {
      case 0:
        dirty.AddImu(e.imu);
        last_imu = e.imu.stamp_ns;
        break;
      case 1:
        dirty.AddGnss(e.gnss);
        break;
      case 2:
        dirty.AddVio(e.vio);
        break;
      case 3:
        dirty.AddMag(e.mag);
        break;
    }
    if (e.kind != 0 || !dirty.initialised() || (++injected % 50) != 0) continue;
    // IMU.
    ImuSample imu = e.imu;
    imu.stamp_ns += 1;  // would be a valid new stamp
    ImuSample bad = imu;
    bad.f_B.x() = kNaN;
    EXPECT_FALSE(dirty.AddImu(bad));
    bad = imu;
    bad.w_B.z() = kInf;
    EXPECT_FALSE(dirty.AddImu(bad));
    bad = imu;
    bad.f_B = Eigen::Vector3d(0, 0, 17 * synth::kG);
    EXPECT_FALSE(dirty.AddImu(bad));
    bad = imu;
    bad.w_B = Eigen::Vector3d(36.0, 0, 0);
    EXPECT_FALSE(dirty.AddImu(bad));
    bad = imu;
    bad.stamp_ns = last_imu - ToNs(0.01);
    EXPECT_FALSE(dirty.AddImu(bad));
    // GNSS (stamped at the newest IMU time, otherwise valid).
    GnssSample g;
    g.stamp_ns = last_imu;
    g.p_WA = traj.p_WB(last_imu * 1e-9);
    g.covariance = Eigen::Matrix3d::Identity() * 4e-4;
    GnssSample gb = g;
    gb.p_WA.y() = kNaN;
    EXPECT_FALSE(dirty.AddGnss(gb));
    gb = g;
    gb.p_WA.x() = 1e9;
    EXPECT_FALSE(dirty.AddGnss(gb));
    gb = g;
    gb.covariance(1, 1) = -1e-4;
    EXPECT_FALSE(dirty.AddGnss(gb));
    gb = g;
    gb.covariance(0, 1) = 1.0;  // not symmetric
    EXPECT_FALSE(dirty.AddGnss(gb));
    gb = g;
    gb.fix_type = GnssFixType::kNoFix;
    EXPECT_FALSE(dirty.AddGnss(gb));
    gb = g;
    gb.stamp_ns = last_imu - ToNs(5.0);
    EXPECT_FALSE(dirty.AddGnss(gb));
    gb = g;
    gb.stamp_ns = last_imu + ToNs(2.0);
    EXPECT_FALSE(dirty.AddGnss(gb));
    // VIO.
    VioSample v;
    v.stamp_ns = last_imu;
    VioSample vb = v;
    vb.q_OB.coeffs() << 0.1, 0.2, 0.3, 0.4;  // |q| = 0.55
    EXPECT_FALSE(dirty.AddVio(vb));
    vb = v;
    vb.q_OB.w() = kNaN;
    EXPECT_FALSE(dirty.AddVio(vb));
    vb = v;
    vb.pose_covariance(4, 4) = -1.0;
    EXPECT_FALSE(dirty.AddVio(vb));
    vb = v;
    vb.pose_covariance(0, 0) = kInf;
    EXPECT_FALSE(dirty.AddVio(vb));
    vb = v;
    vb.has_velocity = true;
    vb.v_OB_O = Eigen::Vector3d(500.0, 0, 0);
    EXPECT_FALSE(dirty.AddVio(vb));
    vb = v;
    vb.stamp_ns = last_imu - ToNs(5.0);
    EXPECT_FALSE(dirty.AddVio(vb));
    // Magnetometer.
    MagSample m;
    m.stamp_ns = last_imu;
    m.m_B = Eigen::Vector3d(kNaN, 0, 0);
    EXPECT_FALSE(dirty.AddMag(m));
    m.m_B = Eigen::Vector3d::Zero();
    EXPECT_FALSE(dirty.AddMag(m));
    m.m_B = Eigen::Vector3d(0.3, 0.1, -0.4);
    m.stamp_ns = last_imu + ToNs(1.0);
    EXPECT_FALSE(dirty.AddMag(m));
  }
  const Counters& k = dirty.counters();
  const uint64_t rounds = k.Rejected(Input::kImu, RejectReason::kTimeBackwards);
  ASSERT_GT(rounds, 10u);
  EXPECT_EQ(k.Rejected(Input::kImu, RejectReason::kNonFinite), 2 * rounds);
  EXPECT_EQ(k.Rejected(Input::kImu, RejectReason::kOutOfRange), 2 * rounds);
  EXPECT_EQ(k.Rejected(Input::kGnss, RejectReason::kNonFinite), rounds);
  EXPECT_EQ(k.Rejected(Input::kGnss, RejectReason::kOutOfRange), rounds);
  EXPECT_EQ(k.Rejected(Input::kGnss, RejectReason::kBadCovariance), 2 * rounds);
  EXPECT_EQ(k.Rejected(Input::kGnss, RejectReason::kNoFix), rounds);
  EXPECT_EQ(k.Rejected(Input::kGnss, RejectReason::kTooOld), rounds);
  EXPECT_EQ(k.Rejected(Input::kGnss, RejectReason::kTooFarInFuture), rounds);
  EXPECT_EQ(k.Rejected(Input::kVio, RejectReason::kBadQuaternion), rounds);
  EXPECT_EQ(k.Rejected(Input::kVio, RejectReason::kNonFinite), 2 * rounds);  // NaN q, Inf var
  EXPECT_EQ(k.Rejected(Input::kVio, RejectReason::kBadCovariance), rounds);
  EXPECT_EQ(k.Rejected(Input::kVio, RejectReason::kOutOfRange), rounds);
  // (the clean stream has one VIO sample stamped exactly at initialisation: too old in both)
  EXPECT_EQ(k.Rejected(Input::kVio, RejectReason::kTooOld),
            rounds + clean.counters().Rejected(Input::kVio, RejectReason::kTooOld));
  EXPECT_EQ(k.Rejected(Input::kMag, RejectReason::kNonFinite), rounds);
  EXPECT_EQ(k.Rejected(Input::kMag, RejectReason::kOutOfRange), rounds);
  EXPECT_EQ(k.Rejected(Input::kMag, RejectReason::kTooFarInFuture), rounds);
  // Nothing leaked into the state: identical to the run without bad samples.
  const Estimate ec = *clean.GetEstimate();
  const Estimate ed = *dirty.GetEstimate();
  EXPECT_TRUE(ed.p_WB.allFinite() && ed.pose_covariance.allFinite());
  EXPECT_LT((ec.p_WB - ed.p_WB).norm(), 1e-9);
  EXPECT_LT((ec.pose_covariance - ed.pose_covariance).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(clean.counters().Accepted(Input::kGnss), k.Accepted(Input::kGnss));
}

TEST(Estimator, BufferIsBoundedAndTooOldSamplesAreCounted) {
  const Trajectory traj = synth::Static(Eigen::Vector3d(0, 0, 2), 0.0);
  SensorConfig c;
  c.duration_s = 5.0;
  c.gnss_delay_min_s = c.gnss_delay_max_s = 0.6;  // later than the 0.5 s buffer below
  EstimatorOptions o = TestOptions();
  o.buffer_duration_s = 0.5;
  Estimator est(o);
  const std::vector<Event> events = Generate(traj, c);
  RunEvents(&est, events, traj);
  EXPECT_FALSE(est.initialised()) << est.counters().ToString();  // every fix arrived too late
  EXPECT_GT(est.counters().Rejected(Input::kGnss, RejectReason::kTooOld), 40u);
}

}  // namespace
}  // namespace magpie::estimation
