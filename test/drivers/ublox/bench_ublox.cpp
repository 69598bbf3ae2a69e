// magpie_bench_ublox: the cost of one navigation epoch (NAV-PVT + NAV-HPPOSLLH, 144 bytes).
//   BM_ParseDecodeMapEpoch/<chunk>  parse + decode + pair + NavSatFix mapping, the bytes fed in
//                                   chunks of <chunk> bytes (0: the epoch in one read)
//   BM_PtyToSubscriber              the emulator writes an epoch to the pty -> the driver reads,
//                                   parses, publishes -> a subscriber's callback in the same
//                                   participant (manual time: wall time of that round; median,
//                                   p99, max as counters); the driver's own read() -> Publish()
//                                   returned (mean, max) as counters
// Target (issue 17): <= 1 ms from a frame's arrival to its publication.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "../../runtime/test_util.hpp"
#include "magpie/runtime/context.hpp"
#include "magpie/runtime/executor.hpp"
#include "magpie/ublox/stream.hpp"
#include "magpie/ublox/ublox_gnss_component.hpp"
#include "ublox_emulator.hpp"

namespace {

namespace rt = magpie::runtime;
using namespace magpie::ublox;

void BM_ParseDecodeMapEpoch(benchmark::State& state) {
  testing::UbloxEmulator emulator;
  std::vector<std::vector<uint8_t>> epochs;
  for (int i = 0; i < 64; ++i) epochs.push_back(emulator.EpochBytes(i));
  const size_t chunk = static_cast<size_t>(state.range(0));
  UbxStream stream(true, 50'000'000);
  std::vector<GnssFix> fixes;
  MappingOptions options;
  NavSatFixFields out;
  int64_t now = 0;
  size_t i = 0;
  for (auto _ : state) {
    const std::vector<uint8_t>& e = epochs[i++ % epochs.size()];
    fixes.clear();
    const size_t step = chunk == 0 ? e.size() : chunk;
    for (size_t pos = 0; pos < e.size(); pos += step) {
      stream.Feed(e.data() + pos, std::min(step, e.size() - pos), ++now, &fixes);
    }
    for (const GnssFix& f : fixes) benchmark::DoNotOptimize(ToNavSatFix(f, options, &out));
    benchmark::DoNotOptimize(out);
  }
  if (stream.counters().assembler.epochs != static_cast<uint64_t>(state.iterations())) {
    state.SkipWithError("not one epoch per iteration");
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * epochs[0].size()));
}
BENCHMARK(BM_ParseDecodeMapEpoch)->Arg(0)->Arg(16)->Arg(1);

class Probe : public rt::Component {
 public:
  bool WaitFor(uint64_t n) {
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_for(lock, std::chrono::seconds(10), [&] { return count_ >= n; });
  }

 protected:
  rt::CallbackReturn OnConfigure() override {
    sub_ = CreateSubscription<sensor_msgs::msg::NavSatFix>(AgentTopic("gnss/fix"), "sensor",
                                                           [this](const sensor_msgs::msg::NavSatFix&) {
                                                             std::lock_guard<std::mutex> lock(mutex_);
                                                             ++count_;
                                                             cv_.notify_all();
                                                           });
    return rt::CallbackReturn::kSuccess;
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  uint64_t count_ = 0;
  std::shared_ptr<rt::Subscription<sensor_msgs::msg::NavSatFix>> sub_;
};

void BM_PtyToSubscriber(benchmark::State& state) {
  testing::UbloxEmulator emulator;
  rt::WallClock clock;
  rt::Executor executor(clock);
  std::string error;
  auto context = rt::Context::Create({"mav1", rt::testing::UniqueDomain(0), rt::testing::QosFile()}, executor, &error);
  if (!context) {
    state.SkipWithError(error.c_str());
    return;
  }
  UbloxGnssComponent gnss;
  rt::GivenParameters given;
  given["device"] = rt::GivenValue{false, emulator.device(), {}, "bench: device"};
  gnss.Bind(*context, "gnss", given);
  Probe probe;
  probe.Bind(*context, "probe");
  if (!gnss.Configure(&error) || !gnss.Activate(&error) || !probe.Configure(&error) || !probe.Activate(&error)) {
    state.SkipWithError(error.c_str());
    return;
  }
  std::thread spin([&] { executor.Spin(); });
  uint64_t n = 0;
  bool ok = true;
  std::vector<double> rounds;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    emulator.SendEpoch(static_cast<int>(n % 1000));
    ok = probe.WaitFor(++n);
    const auto t1 = std::chrono::steady_clock::now();
    rounds.push_back(std::chrono::duration<double>(t1 - t0).count());
    state.SetIterationTime(rounds.back());
    if (!ok) break;
  }
  executor.Shutdown();
  spin.join();
  probe.Shutdown();
  gnss.Shutdown();
  if (!ok) {
    state.SkipWithError("no NavSatFix within 10 s");
    return;
  }
  const UbloxGnssCounters c = gnss.counters();
  state.counters["arrival_to_publish_mean_us"] =
      c.latency_count ? static_cast<double>(c.latency_sum_ns) / static_cast<double>(c.latency_count) * 1e-3 : 0.0;
  state.counters["arrival_to_publish_max_us"] = static_cast<double>(c.latency_max_ns) * 1e-3;
  state.counters["over_1ms"] = static_cast<double>(c.latency_over_1ms);
  state.counters["epochs"] = static_cast<double>(c.published);
  std::sort(rounds.begin(), rounds.end());
  if (!rounds.empty()) {
    state.counters["round_median_us"] = rounds[rounds.size() / 2] * 1e6;
    state.counters["round_p99_us"] = rounds[rounds.size() * 99 / 100] * 1e6;
    state.counters["round_max_us"] = rounds.back() * 1e6;
  }
}
BENCHMARK(BM_PtyToSubscriber)->UseManualTime()->Unit(benchmark::kMicrosecond)->Iterations(2000);

}  // namespace

BENCHMARK_MAIN();
