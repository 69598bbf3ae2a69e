// magpie_bench_gripper_mcu: from a STATE frame's arrival to the decoded state (target <= 1 ms).
//
//   BM_ParseStateFrame         22 bytes -> Message (the streaming parser alone)
//   BM_StateFrameToSample      22 bytes -> StateSample on the host clock (parser + link + clock)
//   BM_PtyWriteToRawReceived   the emulated MCU's write() of a STATE on the pty master -> the
//                              driver's I/O thread reads, decodes, maps the time, hands it to the
//                              executor -> gripper/raw published -> received by a subscriber in
//                              the same participant (manual time per frame; wall clock). The
//                              driver's own figure, read() -> Publish() returned, is reported as
//                              the counters read_to_publish_mean_us / _max_us.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "magpie/gripper_mcu/gripper_mcu_component.hpp"
#include "magpie/gripper_mcu/link.hpp"
#include "magpie/gripper_mcu/protocol.hpp"
#include "magpie/runtime/context.hpp"
#include "magpie/runtime/domain.hpp"
#include "magpie/runtime/executor.hpp"
#include "magpie_msgs/msg/gripper_state.hpp"
#include "pty_mcu.hpp"

namespace magpie::gripper_mcu {
namespace {

namespace rt = magpie::runtime;

std::vector<std::vector<uint8_t>> StateFrames(size_t n) {
  std::vector<std::vector<uint8_t>> frames;
  for (size_t i = 0; i < n; ++i) {
    State s;
    s.mcu_time_us = static_cast<uint32_t>(i * 20'000);
    s.magnet = MagnetState::kOn;
    s.hall = {1200, 1190, 1210, 605};
    s.pulse_count = 3;
    frames.push_back(EncodeFrame(s));
  }
  return frames;
}

void BM_ParseStateFrame(benchmark::State& state) {
  const auto frames = StateFrames(1024);
  Parser parser;
  size_t i = 0;
  uint64_t got = 0;
  for (auto _ : state) {
    const auto& f = frames[i++ & 1023];
    parser.Feed(f.data(), f.size(), [&](const Message& m) {
      benchmark::DoNotOptimize(&m);
      ++got;
    });
  }
  if (got != static_cast<uint64_t>(state.iterations())) state.SkipWithError("frames lost");
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * frames[0].size()));
}
BENCHMARK(BM_ParseStateFrame);

void BM_StateFrameToSample(benchmark::State& state) {
  const auto frames = StateFrames(1 << 16);
  GripperLink link;
  int64_t now = 1'000'000'000;
  link.Start(now);
  link.OnMessage(HelloAck{kProtocolVersion, 1}, now);
  link.OnMessage(ConfigAck{link.options().state_rate_hz, ConfigResult::kOk}, now);
  std::vector<StateSample> out;
  std::vector<uint8_t> discard;
  size_t i = 0;
  for (auto _ : state) {
    const auto& f = frames[i & 0xFFFF];
    now = 1'000'000'000 + static_cast<int64_t>(i) * 20'000'000 + 1'000'000;
    ++i;
    link.OnBytes(f.data(), f.size(), now);
    link.TakeStates(&out);
    benchmark::DoNotOptimize(out.data());
    out.clear();
  }
  if (link.counters().states != static_cast<uint64_t>(state.iterations())) {
    state.SkipWithError("states lost");
  }
  link.TakeOutput(&discard);
}
BENCHMARK(BM_StateFrameToSample);

// Receives gripper/raw and notes the wall time.
class Listener : public rt::Component {
public:
  uint64_t count() {
    std::lock_guard<std::mutex> lock(mutex_);
    return count_;
  }
  bool WaitBeyond(uint64_t n, int64_t* rx_ns) {
    std::unique_lock<std::mutex> lock(mutex_);
    const bool ok = cv_.wait_for(lock, std::chrono::seconds(1), [&] { return count_ > n; });
    *rx_ns = last_rx_ns_;
    return ok;
  }

protected:
  rt::CallbackReturn OnConfigure() override {
    sub_ = CreateSubscription<magpie_msgs::msg::GripperState>(
        AgentTopic("gripper/raw"), "sensor", [this](const magpie_msgs::msg::GripperState&) {
          const int64_t now = NowNs();
          {
            std::lock_guard<std::mutex> lock(mutex_);
            ++count_;
            last_rx_ns_ = now;
          }
          cv_.notify_all();
        });
    return rt::CallbackReturn::kSuccess;
  }

private:
  std::shared_ptr<rt::Subscription<magpie_msgs::msg::GripperState>> sub_;
  std::mutex mutex_;
  std::condition_variable cv_;
  uint64_t count_ = 0;
  int64_t last_rx_ns_ = 0;
};

void BM_PtyWriteToRawReceived(benchmark::State& state) {
  testing::FirmwareOptions fo;
  fo.stream = false;  // STATE only when the benchmark asks
  testing::PtyMcu mcu(fo);
  if (!mcu.ok()) {
    state.SkipWithError(mcu.error().c_str());
    return;
  }
  rt::WallClock clock;
  rt::Executor executor(clock);
  std::string error;
  auto context = rt::Context::Create({"mav1", rt::ReserveLocalDomain(0),
                                      std::string(MAGPIE_SOURCE_DIR) + "/bringup/qos_profiles.xml"},
                                     executor, &error);
  if (!context) {
    state.SkipWithError(error.c_str());
    return;
  }
  rt::GivenParameters p;
  p["device"] = {false, mcu.device(), {}, "bench: device"};
  p["link_timeout_s"] = {false, "10", {}, "bench: link_timeout_s"};  // no stream to keep it alive
  GripperMcuComponent driver;
  driver.Bind(*context, "gripper_mcu", p);
  Listener listener;
  listener.Bind(*context, "listener");
  if (!driver.Configure(&error) || !driver.Activate(&error) || !listener.Configure(&error) ||
      !listener.Activate(&error)) {
    state.SkipWithError(error.c_str());
    return;
  }
  std::thread spin([&] { executor.Spin(); });
  std::vector<double> latencies_us;
  for (auto _ : state) {
    const uint64_t n = listener.count();
    mcu.EmitStateNow();
    int64_t rx_ns = 0;
    if (!listener.WaitBeyond(n, &rx_ns)) {
      state.SkipWithError("no gripper/raw within 1 s");
      break;
    }
    const int64_t written = mcu.Snapshot().last_state_write_wall_ns;
    const double s = static_cast<double>(rx_ns - written) * 1e-9;
    state.SetIterationTime(s);
    latencies_us.push_back(s * 1e6);
  }
  executor.Shutdown();
  spin.join();
  const GripperMcuCounters c = driver.counters();
  listener.Shutdown();
  driver.Shutdown();
  if (!latencies_us.empty()) {
    std::sort(latencies_us.begin(), latencies_us.end());
    state.counters["p50_us"] = latencies_us[latencies_us.size() / 2];
    state.counters["p99_us"] = latencies_us[latencies_us.size() * 99 / 100];
    state.counters["max_us"] = latencies_us.back();
  }
  if (c.latency_samples > 0) {
    state.counters["read_to_publish_mean_us"] =
        static_cast<double>(c.latency_sum_ns) / static_cast<double>(c.latency_samples) * 1e-3;
    state.counters["read_to_publish_max_us"] = static_cast<double>(c.latency_max_ns) * 1e-3;
  }
}
BENCHMARK(BM_PtyWriteToRawReceived)
    ->UseManualTime()
    ->Iterations(3000)
    ->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace magpie::gripper_mcu

BENCHMARK_MAIN();
