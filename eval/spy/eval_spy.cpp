// magpie_eval_spy: what the spy costs on a camera stream (issue 16: `hz` and `echo` keep up on a
// 2048x1536 image topic at 20 Hz, `hz`/`bw` cost <= 5 % of one core). This process publishes
// sensor_msgs/Image at --rate on --topic with magpie's participant and "sensor" QoS profiles
// (bringup/qos_profiles.xml) on a domain it reserves; for each encoding it then runs, one after
// the other, each as a process of its own:
//   raw   this binary as a bare Fast DDS reader that only counts (the baseline: the spy's
//         participant and reader QoS, the pass-through type without the copy, no discovery graph)
//   hz    magpie_spy hz TOPIC --domain N
//   bw    magpie_spy bw TOPIC --domain N
//   echo  magpie_spy echo TOPIC --domain N (stdout read here: an image prints as a dozen lines)
// Each child gets discovery, a first sample and --warmup seconds, then a --seconds window over
// which its CPU time (utime + stime, /proc/<pid>/stat) is taken as a share of one core, and the
// samples it reports (what it prints once a second; echo: one per `---`) are compared with the
// images this process wrote over the same interval. `lost` is what the reader itself reports:
// gaps in the writer's RTPS sequence numbers (one per write), i.e. images written that never
// reached its listener. Figures in docs/results.md ("Spy cost (issue 16)").
//   magpie_eval_spy [--seconds S] [--warmup S] [--camera WxH] [--rate HZ]
//                   [--encoding mono8,rgb8] [--modes raw,hz,bw,echo] [--topic T] [--qos FILE]
//                   [--spy PATH]
// (internal: magpie_eval_spy --raw-reader TOPIC --domain N, the baseline child)
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <signal.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "magpie/common/cli.hpp"
#include "magpie/recording/raw_type.hpp"
#include "magpie/runtime/domain.hpp"
#include "magpie/runtime/qos.hpp"
#include "sensor_msgs/msg/image.hpp"

namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;

namespace {

constexpr const char* kTool = "magpie_eval_spy";

std::atomic<bool> g_stop{false};

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double ProcessCpuS() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

// utime + stime of a process in seconds (/proc/<pid>/stat fields 14 and 15); -1 if gone.
double ChildCpuS(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
  const std::string s((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const size_t close = s.rfind(')');
  if (close == std::string::npos) return -1.0;
  std::istringstream in(s.substr(close + 2));
  std::string field;
  unsigned long long utime = 0, stime = 0;
  for (int i = 3; i <= 15 && in >> field; ++i) {
    if (i == 14) utime = std::stoull(field);
    if (i == 15) stime = std::stoull(field);
  }
  return static_cast<double>(utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

// ---- The baseline child: a reader that only counts -------------------------------------------

// The spy's own reader setup (spy_main.cpp, Spy::Reader with keep = false) without its discovery
// graph, rate window or printing beyond one line a second.
int RawReader(const std::string& topic, int domain) {
  struct sigaction sa {};
  sa.sa_handler = [](int) { g_stop.store(true); };
  sigemptyset(&sa.sa_mask);
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
  auto* f = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos pq = fdds::PARTICIPANT_QOS_DEFAULT;
  pq.name("magpie_eval_spy_raw");
  fdds::DomainParticipant* participant = f->create_participant(domain, pq);
  if (participant == nullptr) return 1;
  const std::string type_name = sensor_msgs::msg::ImagePubSubType().getName();
  fdds::TypeSupport support(new magpie::recording::RawType(type_name, false, nullptr, false));
  support.register_type(participant);
  fdds::Topic* t = participant->create_topic(topic, type_name, fdds::TOPIC_QOS_DEFAULT);
  fdds::Subscriber* sub = participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  fdds::DataReaderQos q = fdds::DATAREADER_QOS_DEFAULT;
  q.reliability().kind = fdds::BEST_EFFORT_RELIABILITY_QOS;
  q.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
  q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = 32;
  q.endpoint().history_memory_policy = rtps::DYNAMIC_REUSABLE_MEMORY_MODE;
  struct Counter final : fdds::DataReaderListener {
    void on_data_available(fdds::DataReader* reader) override {
      fdds::SampleInfo info;
      while (reader->take_next_sample(&raw, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        const uint64_t sn = info.sample_identity.sequence_number().to64long();
        std::lock_guard<std::mutex> lock(mutex);
        ++seen;
        auto [it, first] = last.try_emplace(info.sample_identity.writer_guid(), sn);
        if (!first && sn > it->second) {
          lost += sn - it->second - 1;
          it->second = sn;
        }
      }
    }
    magpie::recording::RawSample raw;
    std::mutex mutex;
    std::map<rtps::GUID_t, uint64_t> last;
    unsigned long long seen = 0, lost = 0;
  } counter;
  if (sub->create_datareader(t, q, &counter, fdds::StatusMask::data_available()) == nullptr) return 1;
  while (!g_stop.load()) {
    for (int i = 0; i < 50 && !g_stop.load(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    std::lock_guard<std::mutex> lock(counter.mutex);
    std::printf("seen %llu lost %llu\n", counter.seen, counter.lost);
    std::fflush(stdout);
  }
  participant->delete_contained_entities();
  f->delete_participant(participant);
  return 0;
}

// ---- The publisher ----------------------------------------------------------------------------

// One camera: a frame written every 1/rate s from its own thread with the "sensor" profile.
class Camera {
 public:
  Camera(int domain, const std::string& topic, int width, int height, const std::string& encoding,
         double rate)
      : rate_(rate) {
    auto* f = fdds::DomainParticipantFactory::get_instance();
    fdds::DomainParticipantQos pq = fdds::PARTICIPANT_QOS_DEFAULT;
    if (f->get_participant_qos_from_profile("magpie_participant", pq) != ReturnCode_t::RETCODE_OK) return;
    pq.name("magpie_eval_spy_camera");
    participant_ = f->create_participant(domain, pq);
    if (participant_ == nullptr) return;
    fdds::TypeSupport support(new sensor_msgs::msg::ImagePubSubType());
    support.register_type(participant_);
    fdds::Topic* t = participant_->create_topic(topic, support.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    fdds::Publisher* pub = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    writer_ = pub->create_datawriter_with_profile(t, "sensor");
    const int channels = encoding == "mono8" ? 1 : 3;
    frame_.header().frame_id("mav1/camera");
    frame_.width(width);
    frame_.height(height);
    frame_.encoding(encoding);
    frame_.step(width * channels);
    frame_.data().resize(static_cast<size_t>(width) * height * channels);
    for (size_t i = 0; i < frame_.data().size(); ++i) frame_.data()[i] = static_cast<uint8_t>(i * 7);
    payload_bytes_ = sensor_msgs::msg::ImagePubSubType().getSerializedSizeProvider(&frame_)();
    thread_ = std::thread([this] { Loop(); });
  }
  ~Camera() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
    if (participant_ == nullptr) return;
    participant_->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }
  bool ok() const { return writer_ != nullptr; }
  uint64_t written() const { return written_.load(); }
  uint32_t payload_bytes() const { return payload_bytes_; }

 private:
  void Loop() {
    const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(1.0 / rate_));
    auto next = std::chrono::steady_clock::now();
    while (!stop_.load()) {
      const auto now = std::chrono::system_clock::now().time_since_epoch();
      const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(now).count();
      frame_.header().stamp().sec(static_cast<int32_t>(ns / 1000000000));
      frame_.header().stamp().nanosec(static_cast<uint32_t>(ns % 1000000000));
      // Each write takes the writer's next RTPS sequence number: the readers' `lost` counts
      // the gaps in them.
      if (writer_ != nullptr && writer_->write(&frame_)) ++written_;
      next += period;
      std::this_thread::sleep_until(next);
    }
  }
  double rate_;
  fdds::DomainParticipant* participant_ = nullptr;
  fdds::DataWriter* writer_ = nullptr;
  sensor_msgs::msg::Image frame_;
  uint32_t payload_bytes_ = 0;
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> written_{0};
  std::thread thread_;
};

// ---- A measured child -------------------------------------------------------------------------

// What a child last reported (cumulative), when it was read and how many images had been
// written by then.
struct Progress {
  double t = 0.0;
  uint64_t seen = 0, lost = 0, written = 0;
  double printed = 0.0;  // hz: its average rate; bw: its MB/s
  bool any = false;
};

class Child {
 public:
  Child(const std::string& mode, const std::vector<std::string>& args, const Camera& camera)
      : mode_(mode), camera_(camera) {
    int fds[2];
    if (pipe(fds) != 0) return;
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    pid_ = fork();
    if (pid_ == 0) {
      dup2(fds[1], 1);
      close(fds[0]);
      close(fds[1]);
      execv(argv[0], argv.data());
      _exit(127);
    }
    close(fds[1]);
    out_ = fdopen(fds[0], "r");
    reader_ = std::thread([this] { Read(); });
  }
  ~Child() {
    Stop();
    if (reader_.joinable()) reader_.join();
    if (out_ != nullptr) std::fclose(out_);
  }
  pid_t pid() const { return pid_; }
  Progress latest() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return latest_;
  }
  // SIGINT (the spy stops its readers and exits), SIGKILL after 5 s.
  void Stop() {
    if (pid_ <= 0) return;
    kill(pid_, SIGINT);
    int status = 0;
    for (int i = 0; i < 250; ++i) {
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    kill(pid_, SIGKILL);
    waitpid(pid_, &status, 0);
    pid_ = -1;
  }

 private:
  void Read() {
    char line[512];
    double rate = 0.0;
    while (out_ != nullptr && std::fgets(line, sizeof line, out_) != nullptr) {
      Progress p;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        p = latest_;
      }
      unsigned long long seen = 0, lost = 0;
      double mbps = 0.0, mean = 0.0;
      bool update = false;
      if (mode_ == "hz") {
        if (std::sscanf(line, "average rate: %lf", &rate) == 1) continue;
        if (std::sscanf(line, " seen: %llu lost: %llu", &seen, &lost) == 2) {
          p.seen = seen, p.lost = lost, p.printed = rate, update = true;
        }
      } else if (mode_ == "bw") {
        if (std::sscanf(line, "%lf MB/s from %llu messages, mean size %lf B, %llu lost", &mbps, &seen,
                        &mean, &lost) == 4) {
          p.seen = seen, p.lost = lost, p.printed = mbps, update = true;
        }
      } else if (mode_ == "echo") {
        if (std::strcmp(line, "---\n") == 0) ++p.seen, update = true;
      } else if (std::sscanf(line, "seen %llu lost %llu", &seen, &lost) == 2) {
        p.seen = seen, p.lost = lost, update = true;
      }
      if (!update) continue;
      p.t = Now();
      p.written = camera_.written();
      p.any = p.seen > 0;
      std::lock_guard<std::mutex> lock(mutex_);
      latest_ = p;
    }
  }
  std::string mode_;
  const Camera& camera_;
  pid_t pid_ = -1;
  FILE* out_ = nullptr;
  std::thread reader_;
  mutable std::mutex mutex_;
  Progress latest_;
};

struct Row {
  std::string mode, encoding;
  bool measured = false;
  double wire_mb_s = 0, rate_hz = 0, printed = 0, cpu = 0, eval_cpu = 0;
  long long written = 0, seen = 0, lost = -1;  // lost -1: the mode does not report it (echo)
  bool keeps_up() const {
    return measured && lost <= 0 && written - seen <= 1 && seen - written <= 1;
  }
};

std::string SelfPath() {
  std::error_code ec;
  return std::filesystem::read_symlink("/proc/self/exe", ec).string();
}

std::vector<std::string> Split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 20.0, warmup = 3.0, rate = 20.0;
  int width = 2048, height = 1536, domain = -1;
  std::string encodings = "mono8,rgb8", modes = "raw,hz,bw,echo";
  std::string topic = "rt/mav1/camera/image_raw", raw_topic;
  std::string qos = std::string(MAGPIE_SOURCE_DIR) + "/bringup/qos_profiles.xml";
  std::string spy = (std::filesystem::path(SelfPath()).parent_path() / "magpie_spy").string();
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "magpie_eval_spy: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--seconds") seconds = magpie::common::RequireDoubleArg(kTool, a, next(), 0.1, 3600.0);
    else if (a == "--warmup") warmup = magpie::common::RequireDoubleArg(kTool, a, next(), 0.0, 3600.0);
    else if (a == "--rate") rate = magpie::common::RequireDoubleArg(kTool, a, next(), 0.1, 10000.0);
    else if (a == "--camera") {
      if (std::sscanf(next().c_str(), "%dx%d", &width, &height) != 2) return 2;
    } else if (a == "--encoding") encodings = next();
    else if (a == "--modes") modes = next();
    else if (a == "--topic") topic = next();
    else if (a == "--qos") qos = next();
    else if (a == "--spy") spy = next();
    else if (a == "--raw-reader") raw_topic = next();
    else if (a == "--domain") domain = static_cast<int>(magpie::common::RequireIntArg(kTool, a, next(), 0, 232));
    else {
      std::fprintf(stderr, "usage: magpie_eval_spy [--seconds S] [--warmup S] [--camera WxH] [--rate HZ] "
                           "[--encoding mono8,rgb8] [--modes raw,hz,bw,echo] [--topic T] [--qos FILE] "
                           "[--spy PATH]\n");
      return 2;
    }
  }
  if (!raw_topic.empty()) return RawReader(raw_topic, domain);
  // The spies' windows hold 10000 arrivals: their cumulative counts are exact below that.
  if (!(seconds > 0) || !(warmup >= 0) || !(rate > 0) || width <= 0 || height <= 0 ||
      (seconds + warmup + 10) * rate > 10000) {
    std::fprintf(stderr, "magpie_eval_spy: expected positive --seconds, --rate, --camera, and "
                         "(seconds + warmup + 10) x rate <= 10000\n");
    return 2;
  }
  for (const auto& e : Split(encodings)) {
    if (e != "mono8" && e != "rgb8") {
      std::fprintf(stderr, "magpie_eval_spy: --encoding: mono8 or rgb8, got '%s'\n", e.c_str());
      return 2;
    }
  }
  for (const auto& m : Split(modes)) {
    if (m != "raw" && m != "hz" && m != "bw" && m != "echo") {
      std::fprintf(stderr, "magpie_eval_spy: --modes: raw, hz, bw or echo, got '%s'\n", m.c_str());
      return 2;
    }
  }
  if (access(spy.c_str(), X_OK) != 0) {
    std::fprintf(stderr, "magpie_eval_spy: %s: not an executable (build magpie_spy, or --spy PATH)\n",
                 spy.c_str());
    return 1;
  }
  std::string error;
  if (!magpie::runtime::LoadQosProfiles(qos, &error)) {
    std::fprintf(stderr, "magpie_eval_spy: %s\n", error.c_str());
    return 1;
  }
  domain = magpie::runtime::ReserveLocalDomain(0, &error);
  if (domain < 0) {
    std::fprintf(stderr, "magpie_eval_spy: %s\n", error.c_str());
    return 1;
  }
  signal(SIGPIPE, SIG_IGN);
  const std::string d = std::to_string(domain);
  std::printf("%dx%d images at %.0f Hz on %s (domain %d, \"sensor\" QoS), per child %.0f s warm-up + "
              "%.0f s window, %u cores\n", width, height, rate, topic.c_str(), domain, warmup, seconds,
              std::thread::hardware_concurrency());
  std::printf("  raw:  %s --raw-reader %s --domain %s\n", SelfPath().c_str(), topic.c_str(), d.c_str());
  for (const char* m : {"hz", "bw", "echo"}) {
    std::printf("  %-5s %s %s %s --domain %s\n", (std::string(m) + ":").c_str(), spy.c_str(), m,
                topic.c_str(), d.c_str());
  }
  std::fflush(stdout);

  std::vector<Row> rows;
  for (const auto& encoding : Split(encodings)) {
    Camera camera(domain, topic, width, height, encoding, rate);
    if (!camera.ok()) {
      std::fprintf(stderr, "magpie_eval_spy: cannot create the image writer (profile \"sensor\")\n");
      return 1;
    }
    for (const auto& mode : Split(modes)) {
      Row row;
      row.mode = mode;
      row.encoding = encoding;
      const std::vector<std::string> args =
          mode == "raw" ? std::vector<std::string>{SelfPath(), "--raw-reader", topic, "--domain", d}
                        : std::vector<std::string>{spy, mode, topic, "--domain", d};
      Child child(mode, args, camera);
      // Discovery and a first sample (up to 20 s), then the warm-up.
      const double t0 = Now();
      while (!child.latest().any && Now() - t0 < 20.0) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
      if (!child.latest().any) {
        std::fprintf(stderr, "magpie_eval_spy: %s %s: no sample reported in 20 s\n", mode.c_str(),
                     encoding.c_str());
        rows.push_back(row);
        continue;
      }
      std::this_thread::sleep_for(std::chrono::duration<double>(warmup));
      const Progress p0 = child.latest();
      const double c0 = ChildCpuS(child.pid()), e0 = ProcessCpuS(), w0 = Now();
      std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
      const Progress p1 = child.latest();
      const double c1 = ChildCpuS(child.pid()), e1 = ProcessCpuS(), w1 = Now();
      child.Stop();
      const double span = p1.t - p0.t;
      if (c0 < 0 || c1 < 0 || span <= 0) {
        std::fprintf(stderr, "magpie_eval_spy: %s %s: the child stopped reporting\n", mode.c_str(),
                     encoding.c_str());
        rows.push_back(row);
        continue;
      }
      row.measured = true;
      row.written = static_cast<long long>(p1.written - p0.written);
      row.seen = static_cast<long long>(p1.seen - p0.seen);
      if (mode != "echo") row.lost = static_cast<long long>(p1.lost - p0.lost);
      row.rate_hz = static_cast<double>(row.seen) / span;
      row.wire_mb_s = 1e-6 * camera.payload_bytes() * static_cast<double>(row.written) / span;
      row.printed = p1.printed;
      row.cpu = 100.0 * (c1 - c0) / (w1 - w0);
      row.eval_cpu = 100.0 * (e1 - e0) / (w1 - w0);
      rows.push_back(row);
    }
  }

  std::printf("\n%-5s %-8s %9s %8s %6s %5s %8s %-14s %11s %8s %s\n", "mode", "encoding", "MB/s_wire",
              "written", "seen", "lost", "rate_Hz", "it_prints", "cpu_%_core", "pub_%", "keeps_up");
  std::map<std::string, double> raw_cpu;
  for (const auto& r : rows) {
    if (!r.measured) {
      std::printf("%-5s %-8s (not measured)\n", r.mode.c_str(), r.encoding.c_str());
      continue;
    }
    char printed[32] = "-";
    if (r.mode == "hz") std::snprintf(printed, sizeof printed, "%.2f Hz", r.printed);
    if (r.mode == "bw") std::snprintf(printed, sizeof printed, "%.2f MB/s", r.printed);
    char lost[24] = "-";
    if (r.lost >= 0) std::snprintf(lost, sizeof lost, "%lld", r.lost);
    std::printf("%-5s %-8s %9.1f %8lld %6lld %5s %8.2f %-14s %11.2f %8.1f %s\n", r.mode.c_str(),
                r.encoding.c_str(), r.wire_mb_s, r.written, r.seen, lost, r.rate_hz, printed, r.cpu,
                r.eval_cpu, r.keeps_up() ? "yes" : "NO");
    if (r.mode == "raw") raw_cpu[r.encoding] = r.cpu;
  }
  std::printf("(written/seen over the same interval, +-1 at its ends; lost: gaps in the writer's "
              "sequence numbers as the reader reports them; pub_%%: this process, the publisher)\n\n");
  bool all_ok = true;
  for (const auto& r : rows) {
    if (!r.measured || r.mode == "raw") continue;
    char ratio[48] = "";
    auto base = raw_cpu.find(r.encoding);
    if (base != raw_cpu.end() && base->second > 0) {
      std::snprintf(ratio, sizeof ratio, ", %.2fx the raw reader", r.cpu / base->second);
    }
    const bool cost_target = r.mode == "hz" || r.mode == "bw";
    const bool ok = r.keeps_up() && (!cost_target || r.cpu <= 5.0);
    all_ok = all_ok && ok;
    std::printf("target %-4s %-5s %s: %.2f %% of one core%s, %s: %s\n", r.mode.c_str(),
                r.encoding.c_str(), cost_target ? "(keeps up, <= 5 % of one core)" : "(keeps up)", r.cpu,
                ratio, r.keeps_up() ? "keeps up" : "does NOT keep up", ok ? "met" : "MISSED");
  }
  return all_ok ? 0 : 1;
}
