// Benchmarks of the simulated world (no rendering, no DDS).
//   magpie_bench_sim_world [--benchmark_filter=...]
// real_time_factor = simulated seconds per wall-clock second on one core.
#include <benchmark/benchmark.h>

#include <string>

#include "magpie/sim/world.hpp"

namespace magpie::sim {
namespace {

const std::string kScenario = std::string(MAGPIE_SOURCE_DIR) + "/bringup/scenarios/mbzirc2017.yaml";

Scenario Mbzirc() {
  auto r = LoadScenarioFile(kScenario);
  if (!r.ok()) throw std::runtime_error(r.ErrorText());
  return *r.scenario;
}

// Take off and hover all three MAVs, so the benchmark measures flight, not resting on the ground.
void TakeOff(World& w) {
  for (int i = 0; i < w.num_agents(); ++i) {
    AttitudeThrustInput u;
    u.thrust_n = 1.1 * w.vehicle(i).params().mass_kg * kGravity;
    w.SetAttitudeThrust(i, u);
  }
  w.Step(3.0);
  for (int i = 0; i < w.num_agents(); ++i) {
    AttitudeThrustInput u;
    u.thrust_n = w.vehicle(i).params().mass_kg * kGravity;
    u.roll_rad = 0.05;
    w.SetAttitudeThrust(i, u);
  }
}

// One physics step (2.5 ms simulated) of the MBZIRC world with 3 MAVs and every sensor, plus
// draining all delivered samples as the DDS layer would.
void BM_WorldStep3Mavs(benchmark::State& state) {
  World w(Mbzirc());
  TakeOff(w);
  SensorSamples samples;
  size_t delivered = 0;
  for (auto _ : state) {
    w.StepOnce();
    for (int i = 0; i < w.num_agents(); ++i) {
      samples.clear();
      w.TakeSensorSamples(i, &samples);
      delivered += samples.total();
    }
    benchmark::DoNotOptimize(delivered);
  }
  const double sim_s_per_iter = w.physics_step_ns() * 1e-9;
  state.counters["real_time_factor"] =
      benchmark::Counter(sim_s_per_iter, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["samples_per_sim_s"] =
      static_cast<double>(delivered) / (state.iterations() * sim_s_per_iter);
}
BENCHMARK(BM_WorldStep3Mavs);

// The same with a 100 ms World::Step (40 physics steps), as a lockstep executor would call it.
void BM_WorldStep100ms3Mavs(benchmark::State& state) {
  World w(Mbzirc());
  TakeOff(w);
  SensorSamples samples;
  for (auto _ : state) {
    w.Step(0.1);
    for (int i = 0; i < w.num_agents(); ++i) {
      samples.clear();
      w.TakeSensorSamples(i, &samples);
    }
    benchmark::DoNotOptimize(samples.imu.data());
  }
  state.counters["real_time_factor"] =
      benchmark::Counter(0.1, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_WorldStep100ms3Mavs)->Unit(benchmark::kMicrosecond);

void BM_MulticopterRk4Step(benchmark::State& state) {
  MulticopterState s;
  s.p_WB = Eigen::Vector3d(0, 0, 10);
  Multicopter mc(MulticopterParams(), s);
  AttitudeThrustInput u;
  u.thrust_n = 3.6 * kGravity;
  double t = 0.0;
  for (auto _ : state) {
    u.roll_rad = 0.1 * std::sin(t);
    t += 0.0025;
    mc.Step(0.0025, u, Eigen::Vector3d(2, 0, 0), 0.0);
    benchmark::DoNotOptimize(mc.state());
  }
}
BENCHMARK(BM_MulticopterRk4Step);

void BM_LoadMbzircScenario(benchmark::State& state) {
  for (auto _ : state) {
    auto r = LoadScenarioFile(kScenario);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_LoadMbzircScenario)->Unit(benchmark::kMicrosecond);

void BM_ExportOctomap(benchmark::State& state) {
  World w(Mbzirc());
  const std::string path = "/tmp/magpie_bench_sim_world.bt";
  std::string error;
  for (auto _ : state) {
    const bool ok = w.ExportOctomap(path, &error, 0.1);
    benchmark::DoNotOptimize(ok);
  }
  std::remove(path.c_str());
}
BENCHMARK(BM_ExportOctomap)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace magpie::sim

BENCHMARK_MAIN();
