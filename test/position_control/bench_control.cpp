// Solve time of the position controller per 100 Hz tick with 0, 2 and 5 agent obstacles.
// The ego MAV (simulator vehicle model) shuttles between (-3,0,2) and (3,0,2) past static agents
// placed so that their constraints become active (the gap between the first two is 3.2 m for
// a required 2 x 1.4 m); only Compute() is timed (manual time).
// Counters: median_us and p99_us over all iterations of a run.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <vector>

#include "closed_loop.hpp"

namespace magpie::control {
namespace {

// CPU time of this thread [us]: excludes time the (shared) machine ran other processes.
double ThreadCpuUs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e6 + ts.tv_nsec * 1e-3;
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())))];
}

std::vector<AgentObstacle> Obstacles(int n) {
  const Eigen::Vector3d spots[5] = {
      {0.0, 1.6, 2.0}, {0.0, -1.6, 2.0}, {2.0, 1.5, 2.0}, {-2.0, -1.5, 2.0}, {0.5, 0.0, 3.4}};
  std::vector<AgentObstacle> out;
  for (int i = 0; i < n; ++i) {
    AgentObstacle a;
    a.id = static_cast<uint32_t>(10 + i);
    a.p_W = spots[i];
    a.priority = 1;  // they outrank the ego: full yield distance
    out.push_back(a);
  }
  return out;
}

void BM_ControllerTick(benchmark::State& state) {
  const int n_obstacles = static_cast<int>(state.range(0));
  PositionControllerOptions o = DefaultControllerOptions();
  o.own_id = 1;
  PositionController controller(o);
  sim::MulticopterState s0;
  s0.p_WB = Eigen::Vector3d(-3, 0, 2);
  sim::Multicopter vehicle(DefaultVehicleParams(), s0);
  std::vector<AgentObstacle> agents = Obstacles(n_obstacles);
  PositionReference ref;
  ref.p_W = Eigen::Vector3d(3, 0, 2);
  std::vector<double> times_us, cpu_us;
  times_us.reserve(1 << 16);
  cpu_us.reserve(1 << 16);
  int max_qp = 0;
  int capped = 0;
  int hard = 0;
  int64_t t_ns = 0;
  int tick = 0;
  for (auto _ : state) {
    if (tick % 400 == 0) ref.p_W.x() = -ref.p_W.x();  // shuttle every 4 s
    for (auto& a : agents) a.stamp_ns = t_ns;
    Odometry odom;
    odom.stamp_ns = t_ns;
    odom.p_WB = vehicle.state().p_WB;
    odom.v_WB_W = vehicle.state().v_WB_W;
    odom.q_WB = vehicle.state().q_WB;
    controller.SetOdometry(odom);
    controller.SetReference(ref);
    controller.SetAgentStates(agents);
    const double c0 = ThreadCpuUs();
    const auto t0 = std::chrono::steady_clock::now();
    const ControlOutput out = controller.Compute(t_ns);
    const auto t1 = std::chrono::steady_clock::now();
    cpu_us.push_back(ThreadCpuUs() - c0);
    max_qp = std::max(max_qp, out.status.qp_iterations);
    capped += !out.status.obstacles_hard && out.status.qp_iterations >= o.nmpc.max_qp_iterations;
    hard += out.status.obstacles_hard ? 1 : 0;
    benchmark::DoNotOptimize(out);
    const double us = std::chrono::duration<double, std::micro>(t1 - t0).count();
    state.SetIterationTime(us * 1e-6);
    times_us.push_back(us);
    const auto& c = out.command;
    for (int i = 0; i < 4; ++i) {
      vehicle.Step(0.0025, {c.roll_rad, c.pitch_rad, c.yaw_rate_radps, c.thrust_n},
                   Eigen::Vector3d::Zero(), 0.0);
    }
    t_ns += 10000000;
    ++tick;
  }
  state.counters["median_us"] = Percentile(times_us, 0.5);
  state.counters["p99_us"] = Percentile(times_us, 0.99);
  state.counters["cpu_median_us"] = Percentile(cpu_us, 0.5);
  state.counters["cpu_p99_us"] = Percentile(cpu_us, 0.99);
  state.counters["max_qp_iterations"] = max_qp;
  state.counters["qp_capped_pct"] = times_us.empty() ? 0.0 : 100.0 * capped / times_us.size();
  state.counters["obstacles"] = n_obstacles;
  state.counters["hard_pct"] = times_us.empty() ? 0.0 : 100.0 * hard / times_us.size();
}

BENCHMARK(BM_ControllerTick)->Arg(0)->Arg(2)->Arg(5)->UseManualTime()->Iterations(3000)
    ->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace magpie::control

BENCHMARK_MAIN();
