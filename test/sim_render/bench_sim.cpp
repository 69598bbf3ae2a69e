// magpie_bench_sim: cost of one downward-camera frame (one core), beside the naive baseline
// (texture + cv::warpPerspective + cv::circle discs) that the design brief measured.
//
//   magpie_bench_sim [--benchmark_filter=...]
//
// After the runs it prints the naive / fast ratio per resolution.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <map>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "magpie/sim/camera_model.hpp"
#include "magpie/sim/renderer.hpp"

namespace {

using magpie::sim::CameraModel;
using magpie::sim::Disc;
using magpie::sim::Distractor;
using magpie::sim::Renderer;
using magpie::sim::RenderOptions;
using magpie::sim::Scene;

double ThreadCpuMs() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

Eigen::Isometry3d Pose(double t) {
  Eigen::Matrix3d R_WC;
  R_WC << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.3 + 0.01 * t, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
               R_WC * Eigen::AngleAxisd(0.08, Eigen::Vector3d::UnitX()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(10.0 + 0.01 * t, 20.0, 5.0);
  return T;
}

// Six discs, four distractors in view, the gripper on: a typical search frame.
Scene MakeScene() {
  Scene scene;
  const char* colors[] = {"red", "green", "blue", "yellow", "orange", "red"};
  for (int i = 0; i < 6; ++i) {
    Disc d;
    d.center_W = Eigen::Vector3d(8.0 + 0.8 * i, 19.0 + 0.4 * (i % 3), 0.0);
    d.color = colors[i];
    scene.discs.push_back(d);
  }
  for (int i = 0; i < 4; ++i) {
    Distractor d;
    d.kind = static_cast<Distractor::Kind>(i);
    d.center_W = Eigen::Vector3d(8.5 + 1.1 * i, 21.5, 0.0);
    d.size_m = 0.3;
    d.aspect = i == Distractor::kStripe ? 0.08 : 0.5;
    d.color = "white";
    scene.distractors.push_back(d);
  }
  return scene;
}

// Frames of `scene` from the moving pose, each rendered as `bands` bands of whole 16-row cells
// one after another (1: the whole frame, as Render does).
void RenderFrames(benchmark::State& state, const RenderOptions& options, const Scene& scene,
                  int bands = 1) {
  const CameraModel cam =
      CameraModel::Default(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  Renderer renderer(cam, options);
  cv::Mat rgb(cam.height, cam.width, CV_8UC3);
  const int band = (cam.height / bands + 15) / 16 * 16;
  uint64_t seed = 0;
  double best_ms = 1e9;
  for (auto _ : state) {
    const double t0 = ThreadCpuMs();
    for (int v = 0; v < cam.height; v += band) {
      renderer.RenderRows(Pose(static_cast<double>(seed % 100)), scene, seed, &rgb, 0.0, v,
                          std::min(v + band, cam.height));
    }
    best_ms = std::min(best_ms, ThreadCpuMs() - t0);
    ++seed;
    benchmark::DoNotOptimize(rgb.data);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());
  // The cheapest single frame (thread CPU time): the cost on a core nobody else disturbs.
  state.counters["best_frame_ms"] = best_ms;
}
void BM_RenderFast(benchmark::State& state) { RenderFrames(state, RenderOptions{}, MakeScene()); }

// The same frames with the kernels capped at SSE2 and at AVX2 (RenderOptions::max_simd): same
// bytes, the wider kernels' gain side by side.
void BM_RenderFastSse2(benchmark::State& state) {
  RenderOptions options;
  options.max_simd = RenderOptions::Simd::kSse2;
  RenderFrames(state, options, MakeScene());
}
void BM_RenderFastAvx2(benchmark::State& state) {
  RenderOptions options;
  options.max_simd = RenderOptions::Simd::kAvx2;
  RenderFrames(state, options, MakeScene());
}

// The same frames rendered as four bands of rows one after another on one thread (how the sim
// bridge shares a frame between threads): the overhead of splitting.
void BM_RenderFourBands(benchmark::State& state) {
  RenderFrames(state, RenderOptions{}, MakeScene(), 4);
}

// Ground only (no objects, no gripper): what the objects and the gripper cost, by difference.
void BM_RenderGroundOnly(benchmark::State& state) {
  RenderOptions options;
  options.gripper_visible = false;
  RenderFrames(state, options, Scene{});
}

// The machine is shared: besides mean and median, report the minimum over repetitions (the
// cost on an otherwise idle core).
double MinOf(const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); }

BENCHMARK(BM_RenderFast)
    ->Args({1024, 768})
    ->Args({2048, 1536})
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(7)
    ->ComputeStatistics("min", MinOf);
BENCHMARK(BM_RenderFourBands)
    ->Args({1024, 768})
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(7)
    ->ComputeStatistics("min", MinOf);
BENCHMARK(BM_RenderGroundOnly)
    ->Args({1024, 768})
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(7)
    ->ComputeStatistics("min", MinOf);
BENCHMARK(BM_RenderFastSse2)
    ->Args({1024, 768})
    ->Args({2048, 1536})
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(7)
    ->ComputeStatistics("min", MinOf);
BENCHMARK(BM_RenderFastAvx2)
    ->Args({1024, 768})
    ->Args({2048, 1536})
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(7)
    ->ComputeStatistics("min", MinOf);

// The baseline: a pre-made ground texture image warped by the ground homography, then the discs
// drawn with cv::circle (anti-aliased), ignoring distortion, vignetting and noise.
void BM_NaiveWarp(benchmark::State& state) {
  const int w = static_cast<int>(state.range(0));
  const int h = static_cast<int>(state.range(1));
  const int interp = static_cast<int>(state.range(2));
  const CameraModel cam = CameraModel::Default(w, h);
  // 12 m x 12 m of ground at 5 mm per texel.
  const int n = 2400;
  cv::Mat texture(n, n, CV_8UC3);
  cv::randu(texture, cv::Scalar(150, 130, 90), cv::Scalar(210, 180, 130));
  cv::GaussianBlur(texture, texture, cv::Size(5, 5), 1.2);
  const double texel = 0.005;
  const Scene scene = MakeScene();
  cv::Mat rgb(h, w, CV_8UC3);
  uint64_t t = 0;
  for (auto _ : state) {
    const Eigen::Isometry3d T_WC = Pose(static_cast<double>(t % 100));
    const Eigen::Isometry3d T_CW = T_WC.inverse();
    // Texture pixel (i, j) -> world (x0 + i texel, y0 + j texel, 0) -> image (pinhole K).
    const double x0 = T_WC.translation().x() - 6.0;
    const double y0 = T_WC.translation().y() - 6.0;
    Eigen::Matrix3d K;
    K << cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1;
    Eigen::Matrix3d A;
    A.col(0) = T_CW.linear().col(0) * texel;
    A.col(1) = T_CW.linear().col(1) * texel;
    A.col(2) = T_CW * Eigen::Vector3d(x0, y0, 0.0);
    const Eigen::Matrix3d H = K * A;
    cv::Matx33d Hcv;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) Hcv(r, c) = H(r, c);
    }
    cv::warpPerspective(texture, rgb, Hcv, rgb.size(), interp);
    for (const Disc& d : scene.discs) {
      const Eigen::Vector3d p = K * (T_CW * d.center_W);
      const double radius = cam.fx * 0.5 * d.diameter_m / p.z();
      constexpr int kShift = 4;
      cv::circle(rgb,
                 cv::Point(static_cast<int>(p.x() / p.z() * (1 << kShift)),
                           static_cast<int>(p.y() / p.z() * (1 << kShift))),
                 static_cast<int>(radius * (1 << kShift)), cv::Scalar(200, 30, 30), cv::FILLED,
                 cv::LINE_AA, kShift);
    }
    ++t;
    benchmark::DoNotOptimize(rgb.data);
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_NaiveWarp)
    ->Args({1024, 768, cv::INTER_LINEAR})
    ->Args({1024, 768, cv::INTER_NEAREST})
    ->Args({2048, 1536, cv::INTER_LINEAR})
    ->Args({2048, 1536, cv::INTER_NEAREST})
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(7)
    ->ComputeStatistics("min", MinOf);

void BM_RendererConstruction(benchmark::State& state) {
  // A new camera model each time would hit the ray map cache; vary nothing and measure the
  // texture + gripper precompute (the ray map is built once, on the first iteration).
  const CameraModel cam =
      CameraModel::Default(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  for (auto _ : state) {
    Renderer renderer(cam, RenderOptions{});
    benchmark::DoNotOptimize(&renderer);
  }
}
BENCHMARK(BM_RendererConstruction)->Args({1024, 768})->Unit(benchmark::kMillisecond)->Iterations(3);

// Console output plus a record of each run's real time, for the ratio table.
class RatioReporter : public benchmark::ConsoleReporter {
public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& run : runs) {
      // CPU time (one thread): the machine is shared, wall time includes waiting for a core.
      if (run.run_type == Run::RT_Aggregate && run.aggregate_name == "min") {
        times_ms[run.run_name.function_name + "/" + run.run_name.args] = run.GetAdjustedCPUTime();
        auto it = run.counters.find("best_frame_ms");
        if (it != run.counters.end()) {
          best_ms[run.run_name.function_name + "/" + run.run_name.args] = it->second.value;
        }
      }
    }
    ConsoleReporter::ReportRuns(runs);
  }
  std::map<std::string, double> times_ms;
  std::map<std::string, double> best_ms;
};

}  // namespace

int main(int argc, char** argv) {
  cv::setNumThreads(1);  // the baseline on one core, like the renderer
  benchmark::Initialize(&argc, argv);
  RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  const char* sizes[][2] = {{"1024", "768"}, {"2048", "1536"}};
  for (const auto& s : sizes) {
    const std::string fast = std::string("BM_RenderFast/") + s[0] + "/" + s[1];
    for (int interp : {cv::INTER_LINEAR, cv::INTER_NEAREST}) {
      const std::string naive =
          std::string("BM_NaiveWarp/") + s[0] + "/" + s[1] + "/" + std::to_string(interp);
      if (reporter.times_ms.count(fast) && reporter.times_ms.count(naive)) {
        if (interp == cv::INTER_LINEAR && reporter.best_ms.count(fast)) {
          std::printf("%sx%s: fast renderer, cheapest single frame %.3f ms\n", s[0], s[1],
                      reporter.best_ms[fast]);
        }
        std::printf(
            "%sx%s (min CPU time over 7 repetitions): fast %.3f ms, naive warpPerspective (%s) "
            "%.3f ms, ratio %.1fx\n",
            s[0], s[1], reporter.times_ms[fast], interp == cv::INTER_LINEAR ? "linear" : "nearest",
            reporter.times_ms[naive], reporter.times_ms[naive] / reporter.times_ms[fast]);
      }
    }
  }
  benchmark::Shutdown();
  return 0;
}
