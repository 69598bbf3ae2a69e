// Benchmarks: detector vs the plain OpenCV baseline on identical frames at 1024x768 and
// 2048x1536, LUT variants and candidate strides, Hungarian 10x10 / 50x50, tracker update.
#include <random>

#include <benchmark/benchmark.h>
#include <opencv2/core/utility.hpp>

#include "magpie/perception/detector.hpp"
#include "magpie/perception/hungarian.hpp"
#include "magpie/perception/tracker.hpp"
#include "synthetic.hpp"

namespace magpie::perception {
namespace {

using testing::BodyPose;
using testing::DownwardT_BC;
using testing::GroundPointAtPixel;

ColorTable Table() {
  ColorTable t;
  ParseColorTableYaml(R"(colors:
  - {name: red, L: [20, 80], a: [35, 127], b: [15, 127], diameter_m: 0.2, shape: disc}
  - {name: green, L: [20, 90], a: [-128, -30], b: [10, 127], diameter_m: 0.2, shape: disc}
  - {name: blue, L: [10, 70], a: [-20, 80], b: [-128, -35], diameter_m: 0.2, shape: disc}
)",
                      "bench", &t);
  return t;
}

struct Frame {
  CameraIntrinsics cam;
  Eigen::Isometry3d T_WB;
  cv::Mat rgb;
};

// 6 discs and 2 distractor squares at 5 m, 10-degree tilt, noisy ground.
const Frame& GetFrame(int scale) {
  static Frame frames[3];
  Frame& f = frames[scale];
  if (!f.rgb.empty()) return f;
  f.cam.width = 1024 * scale;
  f.cam.height = 768 * scale;
  f.cam.fx = f.cam.fy = 600.0 * scale;
  f.cam.cx = 0.5 * (f.cam.width - 1);
  f.cam.cy = 0.5 * (f.cam.height - 1);
  f.cam.k1 = -0.05;
  f.T_WB = BodyPose(Eigen::Vector3d(0, 0, 5), 0.1, -0.1, 0.4);
  const Eigen::Isometry3d T_WC = f.T_WB * DownwardT_BC();
  std::vector<testing::SceneObject> objects;
  const cv::Vec3b colors[3] = {{200, 30, 30}, {40, 160, 50}, {30, 60, 200}};
  for (int i = 0; i < 8; ++i) {
    testing::SceneObject o;
    o.outline = i < 6 ? testing::Outline::kDisc : testing::Outline::kSquare;
    o.center_W = GroundPointAtPixel(
        f.cam, T_WC, Eigen::Vector2d((120 + 110 * i) * scale, (150 + 60 * (i % 5)) * scale), 0.0);
    o.rgb = colors[i % 3];
    objects.push_back(o);
  }
  f.rgb = testing::Render(f.cam, T_WC, objects, cv::Vec3b(90, 110, 70), 3.0, 1, 4);
  return f;
}

void BM_Detector(benchmark::State& state) {
  cv::setNumThreads(1);
  const Frame& f = GetFrame(static_cast<int>(state.range(0)));
  DetectorOptions o;
  o.candidate_stride = static_cast<int>(state.range(1));
  o.lut.bits = static_cast<int>(state.range(2));
  o.lut.samples_per_axis = 1;
  Detector det(Table(), f.cam, DownwardT_BC(), o);
  std::vector<Detection> out;
  for (auto _ : state) {
    det.Detect(ViewOf(f.rgb, "rgb8"), f.T_WB, &out);
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["detections"] = static_cast<double>(out.size());
}
// args: scale (1: 1024x768, 2: 2048x1536), candidate stride, LUT bits.
BENCHMARK(BM_Detector)
    ->Args({1, 4, 6})
    ->Args({1, 4, 5})
    ->Args({1, 2, 6})
    ->Args({1, 1, 6})
    ->Args({2, 4, 6})
    ->Args({2, 8, 6})
    ->Args({2, 1, 6})
    ->Unit(benchmark::kMillisecond);

void BM_Baseline(benchmark::State& state) {
  cv::setNumThreads(1);
  const Frame& f = GetFrame(static_cast<int>(state.range(0)));
  const ColorTable t = Table();
  std::vector<BaselineBlob> blobs;
  for (auto _ : state) {
    BaselineDetect(f.rgb, t, 20.0, &blobs);
    benchmark::DoNotOptimize(blobs.data());
  }
  state.counters["blobs"] = static_cast<double>(blobs.size());
}
BENCHMARK(BM_Baseline)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

void BM_LutBuild(benchmark::State& state) {
  const ColorTable t = Table();
  for (auto _ : state) {
    ColorLut lut(
        t, ColorLutOptions{static_cast<int>(state.range(0)), static_cast<int>(state.range(1))});
    benchmark::DoNotOptimize(lut.data());
  }
}
BENCHMARK(BM_LutBuild)->Args({6, 1})->Args({6, 2})->Args({5, 2})->Unit(benchmark::kMillisecond);

void BM_Hungarian(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(0.0, 10.0);
  Eigen::MatrixXd c(n, n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) c(i, j) = u(rng);
  }
  for (auto _ : state) benchmark::DoNotOptimize(SolveAssignment(c));
}
BENCHMARK(BM_Hungarian)->Arg(10)->Arg(50)->Unit(benchmark::kMicrosecond);

void BM_GatedHungarian(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(0.0, 10.0);
  Eigen::MatrixXd c(n, n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) c(i, j) = u(rng);
  }
  for (auto _ : state) benchmark::DoNotOptimize(SolveGatedAssignment(c, 4.0));
}
BENCHMARK(BM_GatedHungarian)->Arg(10)->Arg(50)->Unit(benchmark::kMicrosecond);

// One update with n tracks and n detections (steady state, all associated).
void BM_TrackerUpdate(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  Tracker tracker;
  std::vector<TrackerDetection> dets(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    dets[static_cast<size_t>(i)].p_W = Eigen::Vector3d(2.0 * i, 0.0, 0.0);
    dets[static_cast<size_t>(i)].color = i % 2 ? "red" : "blue";
  }
  std::int64_t t = 0;
  for (int k = 0; k < 5; ++k) tracker.Update(t += 100000000, dets);
  for (auto _ : state) {
    tracker.Update(t += 100000000, dets);
    benchmark::DoNotOptimize(tracker.tracks().data());
  }
  state.counters["tracks"] = static_cast<double>(tracker.tracks().size());
}
BENCHMARK(BM_TrackerUpdate)->Arg(10)->Arg(50)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace magpie::perception

BENCHMARK_MAIN();
