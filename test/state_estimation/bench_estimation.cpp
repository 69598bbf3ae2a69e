// magpie_bench_estimation: cost of the filter steps on one core.
#include <benchmark/benchmark.h>

#include "magpie/state_estimation/estimator.hpp"
#include "synthetic.hpp"

namespace magpie::estimation {
namespace {

struct Fixture {
  EstimatorOptions options;
  NominalState x;
  StateCovariance P;
  Fixture() {
    x.q_WB = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 0.1, 1).normalized()));
    x.v_WB_W = Eigen::Vector3d(1, 2, 0.1);
    x.yaw_WO_rad = 0.2;
    P = StateCovariance::Identity() * 1e-2;
    options.p_BA = Eigen::Vector3d(0.1, 0.0, 0.2);
    options.p_BV = Eigen::Vector3d(0.1, 0.0, -0.05);
  }
};

void BM_ImuPropagation(benchmark::State& state) {
  Fixture f;
  const Eigen::Vector3d f_B(0.1, -0.2, 9.8);
  const Eigen::Vector3d w_B(0.01, 0.02, 0.3);
  for (auto _ : state) {
    ekf::Propagate(f.options, f_B, w_B, 0.005, &f.x, &f.P);
    benchmark::DoNotOptimize(f.P.data());
  }
}
BENCHMARK(BM_ImuPropagation);

void BM_GnssUpdate(benchmark::State& state) {
  Fixture f;
  const Eigen::Vector3d z = f.x.p_WB + Eigen::Vector3d(0.01, -0.01, 0.02);
  const Eigen::Matrix3d R = Eigen::Matrix3d::Identity() * 4e-4;
  for (auto _ : state) {
    NominalState x = f.x;
    StateCovariance P = f.P;
    benchmark::DoNotOptimize(ekf::UpdateGnss(f.options, z, R, 16.0, true, &x, &P));
    benchmark::DoNotOptimize(P.data());
  }
}
BENCHMARK(BM_GnssUpdate);

void BM_VioUpdate(benchmark::State& state) {
  Fixture f;
  VioSample z;
  z.p_OB = Eigen::Vector3d(1, 2, 3);
  z.q_OB = f.x.q_WB;
  z.has_velocity = state.range(0) != 0;
  z.v_OB_O = Eigen::Vector3d(1, 2, 0);
  const Eigen::Matrix<double, 6, 6> R = Eigen::Matrix<double, 6, 6>::Identity() * 1e-4;
  for (auto _ : state) {
    NominalState x = f.x;
    StateCovariance P = f.P;
    benchmark::DoNotOptimize(
        ekf::UpdateVio(f.options, z, R, Eigen::Vector3d::Zero(), 0.0, true, &x, &P));
    benchmark::DoNotOptimize(P.data());
  }
}
BENCHMARK(BM_VioUpdate)->Arg(0)->Arg(1)->ArgName("with_velocity");

// Whole-estimator costs on a running filter (200 Hz IMU, 10 Hz GNSS 150 ms late, 20 Hz VIO).
struct Running {
  synth::Trajectory traj = synth::Circle(Eigen::Vector3d(0, 0, 5), 10.0, 0.3, 3.0);
  std::vector<synth::Event> events;
  Running() {
    synth::SensorConfig c;
    c.duration_s = 60.0;
    c.gnss_delay_min_s = c.gnss_delay_max_s = 0.15;
    c.vio_delay_s = 0.05;
    events = synth::Generate(traj, c);
  }
};

void BM_EstimatorStream(benchmark::State& state) {
  // Mean cost per IMU sample of the full stream, including replays for late samples.
  const Running run;
  int64_t imu = 0;
  for (auto _ : state) {
    Estimator est{EstimatorOptions{}};
    for (const synth::Event& e : run.events) {
      switch (e.kind) {
        case 0:
          benchmark::DoNotOptimize(est.AddImu(e.imu));
          ++imu;
          break;
        case 1:
          est.AddGnss(e.gnss);
          break;
        case 2:
          est.AddVio(e.vio);
          break;
        case 3:
          est.AddMag(e.mag);
          break;
      }
    }
  }
  // kIsRate | kInvert: seconds per IMU sample; shown with an SI prefix (u = microseconds).
  state.counters["per_imu"] = benchmark::Counter(
      static_cast<double>(imu), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_EstimatorStream)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_DelayedGnssReplay(benchmark::State& state) {
  // One AddGnss 150 ms late: update at its stamp + re-propagation of 30 IMU steps (+ the VIO
  // and magnetometer updates logged in between).
  const Running run;
  Estimator est{EstimatorOptions{}};
  size_t k = 0;
  for (; k < run.events.size() && run.events[k].deliver_ns < synth::ToNs(30.0); ++k) {
    const synth::Event& e = run.events[k];
    if (e.kind == 0) est.AddImu(e.imu);
    if (e.kind == 1) est.AddGnss(e.gnss);
    if (e.kind == 2) est.AddVio(e.vio);
    if (e.kind == 3) est.AddMag(e.mag);
  }
  GnssSample g;
  g.stamp_ns = est.GetEstimate()->stamp_ns - synth::ToNs(0.15);
  g.p_WA = run.traj.p_WB(g.stamp_ns * 1e-9);
  for (auto _ : state) {
    state.PauseTiming();
    Estimator copy = est;
    state.ResumeTiming();
    benchmark::DoNotOptimize(copy.AddGnss(g));
  }
}
BENCHMARK(BM_DelayedGnssReplay)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace magpie::estimation

BENCHMARK_MAIN();
