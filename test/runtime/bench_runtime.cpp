// magpie_bench_runtime: the runtime's overhead over raw Fast DDS, measured side by side.
//
//   Intra/<Api>/<Payload>: one process, publish one sample and have it delivered to a
//     subscriber callback (magpie: Publisher::Publish + Executor::SpinSome, publisher and
//     subscription in one context, i.e. one container: the direct path; MagpieDds the same with
//     intra_process off; raw: DataWriter::write + DataReader::take_next_sample). Same-process
//     delivery in Fast DDS is synchronous.
//   Inter/<Api>/<Payload>: round trip to an echo child process (this binary, re-executed), so
//     one-way latency ~ half of it. magpie's echo runs the single-threaded executor; the raw echo
//     answers from the DDS listener thread.
// Payloads: AgentState (~110 B on the wire), Image 1024x768 rgb8 (2.4 MB), 2048x1536 (9.4 MB).
// Both sides use the same participant profile and the "command" QoS profile.
#include <benchmark/benchmark.h>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "magpie/runtime/domain.hpp"
#include "magpie/runtime/context.hpp"
#include "magpie/runtime/entities.hpp"
#include "magpie/runtime/executor.hpp"
#include "magpie/runtime/qos.hpp"
#include "magpie_msgs/msg/agent_state.hpp"
#include "sensor_msgs/msg/image.hpp"

namespace {
namespace dds = eprosima::fastdds::dds;
namespace rt = magpie::runtime;
using magpie_msgs::msg::AgentState;
using sensor_msgs::msg::Image;

const char* kProfile = "command";

std::string QosFile() { return std::string(MAGPIE_SOURCE_DIR) + "/bringup/qos_profiles.xml"; }
// Domains reserved for this process (magpie/runtime/domain.hpp), one per key.
int Domain(int key = 0) { return magpie::runtime::ReserveLocalDomain(key); }

AgentState MakeAgentState() {
  AgentState s;
  s.agent_id("mav1");
  s.header().frame_id("world");
  s.position().x(12.5);
  s.claim_color("red");
  return s;
}

Image MakeImage(uint32_t w, uint32_t h) {
  Image img;
  img.width(w);
  img.height(h);
  img.step(w * 3);
  img.encoding("rgb8");
  img.data().assign(static_cast<size_t>(w) * h * 3, 0x5a);
  return img;
}

template <class T>
T MakeMessage(int64_t kind) {
  if constexpr (std::is_same_v<T, AgentState>) {
    (void)kind;
    return MakeAgentState();
  } else {
    return kind == 1 ? MakeImage(1024, 768) : MakeImage(2048, 1536);
  }
}

// --- Raw Fast DDS helpers --------------------------------------------------------------------

struct RawParticipant {
  dds::DomainParticipant* participant = nullptr;
  dds::Publisher* pub = nullptr;
  dds::Subscriber* sub = nullptr;
  explicit RawParticipant(int domain) {
    std::string error;
    rt::LoadQosProfiles(QosFile(), &error);
    auto* f = dds::DomainParticipantFactory::get_instance();
    dds::DomainParticipantQos qos;
    f->get_participant_qos_from_profile("magpie_participant", qos);
    participant = f->create_participant(domain, qos);
    pub = participant->create_publisher(dds::PUBLISHER_QOS_DEFAULT);
    sub = participant->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT);
  }
  ~RawParticipant() {
    participant->delete_contained_entities();
    dds::DomainParticipantFactory::get_instance()->delete_participant(participant);
  }
  template <class T>
  dds::Topic* Topic(const std::string& name) {
    dds::TypeSupport ts(new typename magpie::msgs::PubSubTypeOf<T>::type());
    if (participant->find_type(ts.get_type_name()).empty()) ts.register_type(participant);
    if (auto* d = participant->lookup_topicdescription(name)) return static_cast<dds::Topic*>(d);
    return participant->create_topic(name, ts.get_type_name(), dds::TOPIC_QOS_DEFAULT);
  }
  dds::DataWriter* Writer(dds::Topic* t) {
    dds::DataWriterQos q;
    pub->get_datawriter_qos_from_profile(kProfile, q);
    return pub->create_datawriter(t, q);
  }
  dds::DataReader* Reader(dds::Topic* t, dds::DataReaderListener* l = nullptr) {
    dds::DataReaderQos q;
    sub->get_datareader_qos_from_profile(kProfile, q);
    return sub->create_datareader(t, q, l);
  }
};

// --- Intra-process ---------------------------------------------------------------------------

template <class T>
void BM_Intra_Raw(benchmark::State& state) {
  RawParticipant p(Domain());
  dds::Topic* topic = p.Topic<T>("rt/bench/intra_raw");
  dds::DataWriter* w = p.Writer(topic);
  dds::DataReader* r = p.Reader(topic);
  T msg = MakeMessage<T>(state.range(0));
  T out;
  dds::SampleInfo info;
  for (auto _ : state) {
    w->write(&msg);
    if (r->take_next_sample(&out, &info) != ReturnCode_t::RETCODE_OK) {
      state.SkipWithError("sample not delivered synchronously");
      break;
    }
    benchmark::DoNotOptimize(out);
  }
}

// magpie inside one container: the direct path (Intra/Magpie; an AgentState published by
// reference, so copied once; an image lent by the publisher, filled in place and handed over
// without a copy), or every sample through DDS (Intra/MagpieDds, intra_process off).
template <class T, bool kDirect = true>
void BM_Intra_Magpie(benchmark::State& state) {
  rt::SimClock clock;
  rt::Executor executor(clock);
  std::string error;
  rt::ContextOptions o{"bench", Domain(kDirect ? 0 : 3), QosFile()};
  o.intra_process = kDirect;
  auto ctx = rt::Context::Create(o, executor, &error);
  if (!ctx) {
    state.SkipWithError(error.c_str());
    return;
  }
  rt::Publisher<T> pub(*ctx, "rt/bench/intra_magpie", kProfile, nullptr);
  uint64_t received = 0;
  rt::Subscription<T> sub(*ctx, "rt/bench/intra_magpie", kProfile, nullptr,
                          [&](const T& m, const rt::MessageInfo&) {
                            benchmark::DoNotOptimize(m);
                            ++received;
                          });
  // Matched (discovery runs on DDS threads) before timing starts.
  for (int i = 0; i < 1000 && (pub.matched_readers() < 1 || sub.matched_writers() < 1); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  executor.SpinSome();
  T msg = MakeMessage<T>(state.range(0));
  for (auto _ : state) {
    if constexpr (kDirect && std::is_same_v<T, Image>) {
      auto loan = pub.Loan();
      if (loan->data().empty()) *loan = msg;  // the first loan; later ones come back filled
      loan->header().stamp().nanosec(static_cast<uint32_t>(received));
      pub.Publish(std::move(loan));
    } else {
      pub.Publish(msg);
    }
    executor.SpinSome();
  }
  if (received != static_cast<uint64_t>(state.iterations())) {
    state.SkipWithError("samples lost");
  }
}

// --- Inter-process ---------------------------------------------------------------------------

pid_t SpawnEcho(const char* api, int64_t kind, int domain) {
  pid_t pid = fork();
  if (pid == 0) {
    const std::string k = std::to_string(kind), d = std::to_string(domain);
    execl("/proc/self/exe", "magpie_bench_runtime", "--echo", api, k.c_str(), d.c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  return pid;
}

void StopEcho(pid_t pid) {
  kill(pid, SIGTERM);
  int status = 0;
  waitpid(pid, &status, 0);
}

template <class T>
class RawWaiter : public dds::DataReaderListener {
 public:
  void on_data_available(dds::DataReader*) override {
    std::lock_guard<std::mutex> l(m);
    ready = true;
    cv.notify_one();
  }
  bool Wait(dds::DataReader* r, T* out) {
    dds::SampleInfo info;
    for (;;) {
      if (r->take_next_sample(out, &info) == ReturnCode_t::RETCODE_OK && info.valid_data) return true;
      std::unique_lock<std::mutex> l(m);
      if (!cv.wait_for(l, std::chrono::seconds(2), [&] { return ready; })) return false;
      ready = false;
    }
  }
  std::mutex m;
  std::condition_variable cv;
  bool ready = false;
};

template <class T>
void BM_Inter_Raw(benchmark::State& state) {
  const int domain = Domain(1);
  pid_t echo = SpawnEcho("raw", state.range(0), domain);
  {
    RawParticipant p(domain);
    dds::DataWriter* w = p.Writer(p.Topic<T>("rt/bench/ping"));
    RawWaiter<T> waiter;
    dds::DataReader* r = p.Reader(p.Topic<T>("rt/bench/pong"), &waiter);
    T msg = MakeMessage<T>(state.range(0));
    T out;
    // Warm up until the echo answers (discovery).
    bool up = false;
    for (int i = 0; i < 100 && !up; ++i) {
      w->write(&msg);
      up = waiter.Wait(r, &out);
    }
    if (!up) state.SkipWithError("echo process did not answer");
    while (up && waiter.Wait(r, &out)) {
    }
    for (auto _ : state) {
      if (!up) break;
      w->write(&msg);
      if (!waiter.Wait(r, &out)) {
        state.SkipWithError("round trip lost");
        break;
      }
    }
  }
  StopEcho(echo);
}

// The keystore of the secure rows (made once, on first use, in the build tree; the echo child
// finds it through MAGPIE_BENCH_KEYSTORE). Both ends use the "sim" enclave (every topic).
std::string BenchKeystore() {
  static const std::string dir = [] {
    const std::string d = std::string(MAGPIE_BINARY_DIR) + "/tmp_bench_keystore_" + std::to_string(getpid());
    const std::string cmd = "bash '" + std::string(MAGPIE_SOURCE_DIR) + "/bringup/security/make_keystore.sh' '" + d +
                            "' --force > /dev/null 2>&1";
    if (std::system(cmd.c_str()) != 0) return std::string();
    setenv("MAGPIE_BENCH_KEYSTORE", d.c_str(), 1);
    return d;
  }();
  return dir;
}

rt::ContextOptions BenchContext(const char* name, int domain, bool secure) {
  rt::ContextOptions o{name, domain, QosFile()};
  if (secure) {
    const char* ks = std::getenv("MAGPIE_BENCH_KEYSTORE");
    o.security = {ks ? ks : BenchKeystore(), "sim"};
  }
  return o;
}

template <class T, bool kSecure = false>
void BM_Inter_Magpie(benchmark::State& state) {
  const int domain = Domain(2);
  if (kSecure && BenchKeystore().empty()) {
    state.SkipWithError("cannot make a keystore (bringup/security/make_keystore.sh)");
    return;
  }
  pid_t echo = SpawnEcho(kSecure ? "secure" : "magpie", state.range(0), domain);
  {
    rt::WallClock clock;
    rt::Executor executor(clock);
    std::string error;
    auto ctx = rt::Context::Create(BenchContext("bench", domain, kSecure), executor, &error);
    if (!ctx) {
      state.SkipWithError(error.c_str());
      StopEcho(echo);
      return;
    }
    rt::Publisher<T> pub(*ctx, "rt/bench/ping", kProfile, nullptr);
    bool got = false;
    rt::Subscription<T> sub(*ctx, "rt/bench/pong", kProfile, nullptr,
                            [&](const T&, const rt::MessageInfo&) {
                              got = true;
                              executor.Shutdown();  // return from Spin(): the reply is here
                            });
    T msg = MakeMessage<T>(state.range(0));
    auto round_trip = [&](double timeout_s) {
      got = false;
      executor.ResetShutdown();
      pub.Publish(msg);
      std::thread guard;
      std::atomic<bool> done{false};
      guard = std::thread([&] {
        const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
        while (!done.load() && std::chrono::steady_clock::now() < until) {
          std::this_thread::sleep_for(std::chrono::milliseconds(1));
        }
        executor.Shutdown();
      });
      executor.Spin();
      done.store(true);
      guard.join();
      return got;
    };
    bool up = false;
    for (int i = 0; i < 100 && !up; ++i) up = round_trip(0.2);
    if (!up) state.SkipWithError("echo process did not answer");
    for (auto _ : state) {
      if (!up) break;
      got = false;
      executor.ResetShutdown();
      pub.Publish(msg);
      executor.Spin();  // the reply's callback shuts the spin down
    }
  }
  StopEcho(echo);
}

// The echo child: answers every ping with the same sample on pong until SIGTERM.
std::atomic<bool> g_stop{false};
rt::Executor* g_executor = nullptr;
extern "C" void OnTerm(int) {
  g_stop.store(true);
  if (g_executor) g_executor->Shutdown();
}

template <class T>
int RunEcho(const std::string& api, int domain) {
  signal(SIGTERM, OnTerm);
  if (api == "raw") {
    RawParticipant p(domain);
    dds::DataWriter* w = p.Writer(p.Topic<T>("rt/bench/pong"));
    struct Echo : dds::DataReaderListener {
      dds::DataWriter* w;
      T sample;
      void on_data_available(dds::DataReader* r) override {
        dds::SampleInfo info;
        while (r->take_next_sample(&sample, &info) == ReturnCode_t::RETCODE_OK) {
          if (info.valid_data) w->write(&sample);
        }
      }
    } echo;
    echo.w = w;
    p.Reader(p.Topic<T>("rt/bench/ping"), &echo);
    while (!g_stop.load()) pause();
    return 0;
  }
  rt::WallClock clock;
  rt::Executor executor(clock);
  g_executor = &executor;
  std::string error;
  auto ctx = rt::Context::Create(BenchContext("echo", domain, api == "secure"), executor, &error);
  if (!ctx) return 1;
  rt::Publisher<T> pub(*ctx, "rt/bench/pong", kProfile, nullptr);
  rt::Subscription<T> sub(*ctx, "rt/bench/ping", kProfile, nullptr,
                          [&](const T& m, const rt::MessageInfo&) { pub.Publish(m); });
  executor.Spin();
  g_executor = nullptr;
  return 0;
}

#define MAGPIE_BENCH_PAIR(kind, T, arg, label)                                              \
  BENCHMARK(BM_##kind##_Raw<T>)->Name(#kind "/Raw/" label)->Arg(arg)->UseRealTime();      \
  BENCHMARK(BM_##kind##_Magpie<T>)->Name(#kind "/Magpie/" label)->Arg(arg)->UseRealTime();

MAGPIE_BENCH_PAIR(Intra, AgentState, 0, "AgentState")
MAGPIE_BENCH_PAIR(Intra, Image, 1, "Image1024x768")
MAGPIE_BENCH_PAIR(Intra, Image, 2, "Image2048x1536")
BENCHMARK(BM_Intra_Magpie<AgentState, false>)->Name("Intra/MagpieDds/AgentState")->Arg(0)->UseRealTime();
BENCHMARK(BM_Intra_Magpie<Image, false>)->Name("Intra/MagpieDds/Image1024x768")->Arg(1)->UseRealTime();
BENCHMARK(BM_Intra_Magpie<Image, false>)->Name("Intra/MagpieDds/Image2048x1536")->Arg(2)->UseRealTime();
MAGPIE_BENCH_PAIR(Inter, AgentState, 0, "AgentState")
MAGPIE_BENCH_PAIR(Inter, Image, 1, "Image1024x768")
MAGPIE_BENCH_PAIR(Inter, Image, 2, "Image2048x1536")
// DDS Security (builtin PKI-DH, Access-Permissions, AES-GCM-GMAC, governance of make_keystore.sh:
// data and discovery encrypted) beside the rows above.
BENCHMARK(BM_Inter_Magpie<AgentState, true>)->Name("Inter/MagpieSecure/AgentState")->Arg(0)->UseRealTime();
BENCHMARK(BM_Inter_Magpie<Image, true>)->Name("Inter/MagpieSecure/Image1024x768")->Arg(1)->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  if (argc == 5 && std::strcmp(argv[1], "--echo") == 0) {
    const int64_t kind = std::atoll(argv[3]);
    const int domain = std::atoi(argv[4]);
    return kind == 0 ? RunEcho<AgentState>(argv[2], domain) : RunEcho<Image>(argv[2], domain);
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  if (const char* ks = std::getenv("MAGPIE_BENCH_KEYSTORE")) {
    std::error_code ec;
    std::filesystem::remove_all(ks, ec);
  }
  return 0;
}
