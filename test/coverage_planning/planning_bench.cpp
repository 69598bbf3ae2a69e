// Coverage planning figures: split + sweep of the 90x60 m MBZIRC arena for 3 agents (target
// <= 10 ms), the rasterised covered fraction, and A* around a pole.
#include <benchmark/benchmark.h>
#include <octomap/OcTree.h>

#include <algorithm>

#include "magpie/mission/mission_logic.hpp"
#include "magpie/planning/obstacle_map.hpp"
#include "magpie/planning/region_split.hpp"
#include "magpie/planning/sweep_planner.hpp"

namespace magpie::planning {
namespace {

const Polygon2 kArena{{0, 0}, {90, 0}, {90, 60}, {0, 60}};

SweepOptions Sweep() {
  SweepOptions o;
  o.altitude_m = 10.0;
  o.fov_x_rad = 1.2;
  o.fov_y_rad = 0.9;
  o.overlap = 0.2;
  return o;
}

void BM_PlanArena90x60ThreeAgents(benchmark::State& state) {
  const std::vector<Eigen::Vector2d> starts{{40, -6}, {45, -6}, {50, -6}};
  for (auto _ : state) {
    const RegionSplitResult split = SplitArena(kArena, 3, {});
    for (int k = 0; k < 3; ++k) {
      SweepPlan plan = PlanSweep(split.regions[k], starts[k], Sweep());
      benchmark::DoNotOptimize(plan.waypoints.data());
    }
  }
}
BENCHMARK(BM_PlanArena90x60ThreeAgents)->Unit(benchmark::kMicrosecond);

void BM_PlanNonConvexArenaThreeAgents(benchmark::State& state) {
  const Polygon2 l_shape{{0, 0}, {90, 0}, {90, 30}, {50, 30}, {50, 60}, {0, 60}};
  for (auto _ : state) {
    const RegionSplitResult split = SplitArena(l_shape, 3, {});
    for (int k = 0; k < 3; ++k) {
      SweepPlan plan = PlanSweep(split.regions[k], {45, -6}, Sweep());
      benchmark::DoNotOptimize(plan.waypoints.data());
    }
  }
}
BENCHMARK(BM_PlanNonConvexArenaThreeAgents)->Unit(benchmark::kMicrosecond);

void BM_CoveredFraction(benchmark::State& state) {
  const RegionSplitResult split = SplitArena(kArena, 3, {});
  const SweepPlan plan = PlanSweep(split.regions[0], {40, -6}, Sweep());
  const double res = 0.01 * static_cast<double>(state.range(0));
  double f = 0.0;
  for (auto _ : state) {
    f = CoveredFraction(plan, res);
    benchmark::DoNotOptimize(f);
  }
  state.counters["covered_fraction"] = f;
}
BENCHMARK(BM_CoveredFraction)->Arg(5)->Arg(1)->Unit(benchmark::kMicrosecond);

// Worst covered fraction over the 3 regions of three arenas (0: 90x60 rectangle, 1: irregular
// pentagon, 2: L-shape), 5 cm raster, delta = 0.2.
void BM_CoveredFractionArenas(benchmark::State& state) {
  const std::vector<Polygon2> arenas{
      kArena,
      {{0, 0}, {70, -10}, {100, 30}, {60, 70}, {-10, 40}},
      {{0, 0}, {90, 0}, {90, 30}, {50, 30}, {50, 60}, {0, 60}}};
  const Polygon2& arena = arenas[static_cast<size_t>(state.range(0))];
  double worst = 1.0;
  for (auto _ : state) {
    worst = 1.0;
    const RegionSplitResult split = SplitArena(arena, 3, {});
    for (const auto& region : split.regions) {
      const SweepPlan plan = PlanSweep(region, {45, -6}, Sweep());
      worst = std::min(worst, CoveredFraction(plan, 0.05));
    }
    benchmark::DoNotOptimize(worst);
  }
  state.counters["worst_covered_fraction"] = worst;
}
BENCHMARK(BM_CoveredFractionArenas)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond);

void BM_AStarAroundPole(benchmark::State& state) {
  octomap::OcTree tree(0.1);
  for (double z = 0.05; z < 12.0; z += 0.1) {
    for (double x = -0.3; x <= 0.3; x += 0.05) {
      for (double y = -0.3; y <= 0.3; y += 0.05) {
        if (x * x + y * y <= 0.09) {
          tree.updateNode(octomap::point3d(static_cast<float>(45 + x), static_cast<float>(30 + y),
                                           static_cast<float>(z)),
                          true);
        }
      }
    }
  }
  ObstacleMapOptions o;
  o.clearance_m = 1.5;
  o.voxel_size_m = 0.25;
  o.min_W = Eigen::Vector3d(-10, -20, 1);
  o.max_W = Eigen::Vector3d(100, 70, 20);
  const ObstacleMap map(tree, o);
  int expansions = 0;
  for (auto _ : state) {
    const PathResult path = map.FindPath({35, 30, 10}, {55, 30, 10});
    expansions = path.expansions;
    benchmark::DoNotOptimize(path.points_W.data());
  }
  state.counters["expansions"] = expansions;
}
BENCHMARK(BM_AStarAroundPole)->Unit(benchmark::kMillisecond);

// Rasterising the octree into the inflated planning grid (done once at configure time).
void BM_BuildMapFromOctree(benchmark::State& state) {
  octomap::OcTree tree(0.1);
  for (int pole = 0; pole < 5; ++pole) {
    for (double z = 0.05; z < 12.0; z += 0.1) {
      for (double x = -0.3; x <= 0.3; x += 0.05) {
        for (double y = -0.3; y <= 0.3; y += 0.05) {
          if (x * x + y * y <= 0.09) {
            tree.updateNode(octomap::point3d(static_cast<float>(15 * pole + 10 + x),
                                             static_cast<float>(30 + y), static_cast<float>(z)),
                            true);
          }
        }
      }
    }
  }
  ObstacleMapOptions o;
  o.clearance_m = 1.5;
  o.voxel_size_m = 0.25;
  o.min_W = Eigen::Vector3d(-10, -20, 1);
  o.max_W = Eigen::Vector3d(100, 70, 20);
  long blocked = 0;
  for (auto _ : state) {
    const ObstacleMap map(tree, o);
    blocked = map.blocked_voxels();
    benchmark::DoNotOptimize(blocked);
  }
  state.counters["blocked_voxels"] = static_cast<double>(blocked);
}
BENCHMARK(BM_BuildMapFromOctree)->Unit(benchmark::kMillisecond);

// One mission tick while servoing: 10 tracks (the target and 9 others), 2 peers with claims.
void BM_MissionTickServo(benchmark::State& state) {
  const RegionSplitResult split = SplitArena(kArena, 3, {});
  mission::MissionOptions o;
  o.timeouts.servo_s = 1e5;
  std::string error;
  auto logic = mission::MissionLogic::Create(o, PlanSweep(split.regions[0], {40, -6}, Sweep()),
                                             nullptr, &error);
  mission::MissionInputs in;
  in.has_vehicle = in.has_battery = in.has_gripper = true;
  in.battery.voltage_v = 24.0;
  int64_t t = 1'000'000'000;
  in.stamp_ns = in.vehicle.stamp_ns = t;
  in.vehicle.p_WB = Eigen::Vector3d(10, 10, 10);
  in.command = mission::Command::kStart;
  logic->Tick(in);
  in.command = mission::Command::kNone;
  for (int i = 0; i < 9; ++i) {
    mission::TrackedObject tr;
    tr.track_id = static_cast<uint32_t>(i + 2);
    tr.p_WO = Eigen::Vector3d(12 + 3 * i, 30, 0.1);
    tr.color = "blue";
    in.tracks.push_back(tr);
  }
  mission::TrackedObject target;
  target.track_id = 1;
  target.p_WO = Eigen::Vector3d(11, 11, 0.1);
  target.color = "red";
  in.tracks.push_back(target);
  for (const char* id : {"mav2", "mav3"}) {
    mission::PeerState peer;
    peer.agent_id = id;
    peer.claim.active = true;
    peer.claim.color = "green";
    peer.claim.p_WO = Eigen::Vector3d(60, 30, 0);
    peer.claim.priority = 3.0;
    in.peers.push_back(peer);
  }
  for (auto _ : state) {
    t += 50'000'000;
    in.stamp_ns = in.vehicle.stamp_ns = t;
    for (auto& tr : in.tracks) tr.stamp_ns = t;
    for (auto& peer : in.peers) peer.stamp_ns = t;
    const mission::MissionOutput out = logic->Tick(in);
    benchmark::DoNotOptimize(out.reference.p_W.data());
  }
  state.counters["servo"] = logic->mode() == mission::Mode::kServo ? 1 : 0;
}
BENCHMARK(BM_MissionTickServo)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace magpie::planning

BENCHMARK_MAIN();
