// magpie_eval_recorder: what recording costs. One process publishes what one MAV produces (a
// camera image stream plus IMU and odometry at their rates) for --seconds; first without a
// recorder (the baseline), then with the recorder (its own participant, as the magpie_recorder
// component runs in a container) for each compression. Prints per run the process CPU time as a
// share of one core, the recorder's share (run minus baseline), samples recorded and dropped, and
// the bytes written. Figures in docs/results.md ("Flight logs").
//
// --producer context publishes as a MAV's components do: runtime publishers of one container
// (the camera fills loaned images), with no reader in the baseline, so nothing is written to
// DDS. Each run is then made once per --paths entry: `dds`, the recorder reading every topic
// through DDS (the publishers then write to DDS for it), and `tap`, the recorder taking the
// samples from the container's publishers (the component's default: no DDS, no copy queued).
//   magpie_eval_recorder [--seconds S] [--camera WxH] [--rate HZ] [--encoding rgb8|mono8]
//                        [--compression LIST] [--producer raw|context] [--paths dds,tap]
//                        [--out DIR]
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "magpie/common/cli.hpp"
#include "magpie/recording/recorder.hpp"
#include "magpie/runtime/clock.hpp"
#include "magpie/runtime/context.hpp"
#include "magpie/runtime/domain.hpp"
#include "magpie/runtime/executor.hpp"
#include "nav_msgs/msg/odometry.hpp"
#include "sensor_msgs/msg/image.hpp"
#include "sensor_msgs/msg/imu.hpp"

namespace fdds = eprosima::fastdds::dds;

namespace {

constexpr const char* kTool = "magpie_eval_recorder";

double ProcessCpuS() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

// One MAV's sensor traffic: camera at `rate` Hz, IMU at 200 Hz, odometry at 100 Hz, each from
// its own thread at a fixed period, as the drivers and the estimator publish them.
class Producer {
 public:
  Producer(int width, int height, int channels, double rate)
      : width_(width), height_(height), channels_(channels), rate_(rate) {
    // A camera-like frame: smooth gradients plus sensor noise (compresses like a real one, not
    // like white noise), the same every run.
    frame_.width(width);
    frame_.height(height);
    frame_.encoding(channels == 1 ? "mono8" : "rgb8");
    frame_.step(width * channels);
    frame_.data().resize(static_cast<size_t>(width) * height * channels);
    std::mt19937 rng(7);
    std::uniform_int_distribution<int> noise(-6, 6);
    for (int y = 0; y < height; ++y) {
      for (int x = 0; x < width; ++x) {
        uint8_t* p = &frame_.data()[(static_cast<size_t>(y) * width + x) * channels];
        p[0] = static_cast<uint8_t>(std::clamp(90 + x * 60 / width + noise(rng), 0, 255));
        if (channels == 3) {
          p[1] = static_cast<uint8_t>(std::clamp(110 + y * 50 / height + noise(rng), 0, 255));
          p[2] = static_cast<uint8_t>(std::clamp(70 + noise(rng), 0, 255));
        }
      }
    }
  }
  virtual ~Producer() = default;
  uint64_t Run(double seconds) {
    std::atomic<bool> stop{false};
    std::atomic<uint64_t> sent{0};
    auto loop = [&](double hz, auto&& publish) {
      const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
          std::chrono::duration<double>(1.0 / hz));
      auto next = std::chrono::steady_clock::now();
      while (!stop.load()) {
        publish();
        ++sent;
        next += period;
        std::this_thread::sleep_until(next);
      }
    };
    std::thread camera([&] { loop(rate_, [&] { PublishImage(); }); });
    std::thread imu_thread([&] { loop(200.0, [&] { PublishImu(); }); });
    std::thread odom_thread([&] { loop(100.0, [&] { PublishOdometry(); }); });
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
    stop.store(true);
    camera.join();
    imu_thread.join();
    odom_thread.join();
    return sent.load();
  }
  double raw_mb_per_s() const { return 1e-6 * width_ * height_ * channels_ * rate_; }

 protected:
  virtual void PublishImage() = 0;
  virtual void PublishImu() = 0;
  virtual void PublishOdometry() = 0;
  int width_, height_, channels_;
  double rate_;
  sensor_msgs::msg::Image frame_;
};

// Plain Fast DDS writers of one participant.
class RawProducer final : public Producer {
 public:
  RawProducer(int domain, int width, int height, int channels, double rate)
      : Producer(width, height, channels, rate) {
    auto* f = fdds::DomainParticipantFactory::get_instance();
    participant_ = f->create_participant(domain, fdds::PARTICIPANT_QOS_DEFAULT);
    pub_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    image_ = Writer("rt/mav1/camera/image_raw", new sensor_msgs::msg::ImagePubSubType());
    imu_ = Writer("rt/mav1/imu", new sensor_msgs::msg::ImuPubSubType());
    odom_ = Writer("rt/mav1/odometry", new nav_msgs::msg::OdometryPubSubType());
  }
  ~RawProducer() override {
    participant_->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }

 private:
  void PublishImage() override { image_->write(&frame_); }
  void PublishImu() override { imu_->write(&imu_msg_); }
  void PublishOdometry() override { odom_->write(&odom_msg_); }
  fdds::DataWriter* Writer(const std::string& topic, fdds::TopicDataType* type) {
    fdds::TypeSupport support(type);
    support.register_type(participant_);
    fdds::Topic* t = participant_->create_topic(topic, support.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    fdds::DataWriterQos q = fdds::DATAWRITER_QOS_DEFAULT;
    q.reliability().kind = fdds::BEST_EFFORT_RELIABILITY_QOS;  // magpie's "sensor" profile
    q.history().depth = 1;
    q.publish_mode().kind = fdds::SYNCHRONOUS_PUBLISH_MODE;
    q.endpoint().history_memory_policy = eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
    return pub_->create_datawriter(t, q);
  }
  fdds::DomainParticipant* participant_ = nullptr;
  fdds::Publisher* pub_ = nullptr;
  fdds::DataWriter *image_ = nullptr, *imu_ = nullptr, *odom_ = nullptr;
  sensor_msgs::msg::Imu imu_msg_;
  nav_msgs::msg::Odometry odom_msg_;
};

// The publishers of one container (magpie's runtime, "sensor" QoS): the camera fills a loaned
// image in place, as the camera driver and the simulator's renderer do.
class ContextProducer final : public Producer {
 public:
  ContextProducer(int domain, const std::string& qos_file, int width, int height, int channels,
                  double rate, std::string* error)
      : Producer(width, height, channels, rate), executor_(clock_) {
    context_ = magpie::runtime::Context::Create({"mav1", domain, qos_file}, executor_, error);
    if (!context_) return;
    image_ = std::make_unique<magpie::runtime::Publisher<sensor_msgs::msg::Image>>(
        *context_, "rt/mav1/camera/image_raw", "sensor", nullptr);
    imu_ = std::make_unique<magpie::runtime::Publisher<sensor_msgs::msg::Imu>>(
        *context_, "rt/mav1/imu", "sensor", nullptr);
    odom_ = std::make_unique<magpie::runtime::Publisher<nav_msgs::msg::Odometry>>(
        *context_, "rt/mav1/odometry", "sensor", nullptr);
  }
  magpie::runtime::Context* context() { return context_.get(); }
  uint64_t image_dds_writes() const { return image_->published() - image_->dds_skipped(); }

 private:
  void PublishImage() override {
    auto img = image_->Loan();
    img->width(frame_.width());
    img->height(frame_.height());
    img->encoding(frame_.encoding());
    img->step(frame_.step());
    img->data().resize(frame_.data().size());
    // The "exposure": the camera writes each pixel once into the loaned buffer.
    std::memcpy(img->data().data(), frame_.data().data(), frame_.data().size());
    image_->Publish(std::move(img));
  }
  void PublishImu() override { imu_->Publish(imu_msg_); }
  void PublishOdometry() override { odom_->Publish(odom_msg_); }
  magpie::runtime::WallClock clock_;
  magpie::runtime::Executor executor_;
  std::unique_ptr<magpie::runtime::Context> context_;
  std::unique_ptr<magpie::runtime::Publisher<sensor_msgs::msg::Image>> image_;
  std::unique_ptr<magpie::runtime::Publisher<sensor_msgs::msg::Imu>> imu_;
  std::unique_ptr<magpie::runtime::Publisher<nav_msgs::msg::Odometry>> odom_;
  sensor_msgs::msg::Imu imu_msg_;
  nav_msgs::msg::Odometry odom_msg_;
};

}  // namespace

int main(int argc, char** argv) {
  double seconds = 10.0, rate = 20.0;
  int width = 2048, height = 1536;
  std::string compressions = "none,lz4,zstd";
  std::string encoding = "rgb8";
  std::string out = std::filesystem::temp_directory_path().string();
  std::string producer_kind = "raw", paths = "dds";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "magpie_eval_recorder: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--seconds") seconds = magpie::common::RequireDoubleArg(kTool, a, next(), 0.1, 3600.0);
    else if (a == "--rate") rate = magpie::common::RequireDoubleArg(kTool, a, next(), 0.1, 10000.0);
    else if (a == "--camera") {
      if (std::sscanf(next().c_str(), "%dx%d", &width, &height) != 2) return 2;
    } else if (a == "--compression") compressions = next();
    else if (a == "--encoding") encoding = next();
    else if (a == "--out") out = next();
    else if (a == "--producer") producer_kind = next();
    else if (a == "--paths") paths = next();
    else {
      std::fprintf(stderr, "usage: magpie_eval_recorder [--seconds S] [--camera WxH] [--rate HZ] "
                           "[--encoding rgb8|mono8] [--compression none,lz4,zstd,none-nocrc,...] "
                           "[--producer raw|context] [--paths dds,tap] [--out DIR]\n");
      return 2;
    }
  }
  if (!(seconds > 0) || !(rate > 0) || width <= 0 || height <= 0 ||
      (encoding != "rgb8" && encoding != "mono8")) {
    std::fprintf(stderr, "magpie_eval_recorder: expected positive --seconds, --rate and --camera\n");
    return 2;
  }
  if (producer_kind != "raw" && producer_kind != "context") {
    std::fprintf(stderr, "magpie_eval_recorder: --producer: expected raw or context, got '%s'\n",
                 producer_kind.c_str());
    return 2;
  }
  std::vector<std::string> path_list;
  {
    std::stringstream ps(paths);
    for (std::string p; std::getline(ps, p, ',');) {
      if (p != "dds" && (p != "tap" || producer_kind != "context")) {
        std::fprintf(stderr, "magpie_eval_recorder: --paths: expected dds%s, got '%s'\n",
                     producer_kind == "context" ? " or tap" : " (tap needs --producer context)",
                     p.c_str());
        return 2;
      }
      path_list.push_back(p);
    }
  }
  std::string error;
  const int domain = magpie::runtime::ReserveLocalDomain(0, &error);
  if (domain < 0) {
    std::fprintf(stderr, "magpie_eval_recorder: %s\n", error.c_str());
    return 1;
  }
  const int channels = encoding == "mono8" ? 1 : 3;
  const std::string qos_file = std::string(MAGPIE_SOURCE_DIR) + "/bringup/qos_profiles.xml";
  std::unique_ptr<Producer> owned;
  ContextProducer* container = nullptr;
  if (producer_kind == "raw") {
    owned = std::make_unique<RawProducer>(domain, width, height, channels, rate);
  } else {
    auto c = std::make_unique<ContextProducer>(domain, qos_file, width, height, channels, rate, &error);
    if (!c->context()) {
      std::fprintf(stderr, "magpie_eval_recorder: %s\n", error.c_str());
      return 1;
    }
    container = c.get();
    owned = std::move(c);
  }
  Producer& producer = *owned;
  std::printf("one MAV: %dx%d %s at %.0f Hz (%.1f MB/s raw) + IMU 200 Hz + odometry 100 Hz, "
              "%.0f s per run, %u cores\n", width, height, encoding.c_str(), rate, producer.raw_mb_per_s(), seconds,
              std::thread::hardware_concurrency());
  std::printf("producer: %s\n", producer_kind == "raw" ? "plain Fast DDS writers"
                                                       : "one container's runtime publishers");
  std::printf("%-16s %12s %14s %10s %9s %10s %8s %12s\n", "run", "cpu_%_core", "recorder_%",
              "recorded", "dropped", "MB_written", "ratio", "images_dds");
  auto measure = [&](auto&& body) {
    const double c0 = ProcessCpuS();
    const auto w0 = std::chrono::steady_clock::now();
    body();
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    return 100.0 * (ProcessCpuS() - c0) / wall;
  };
  uint64_t sent = 0;
  const double baseline = measure([&] { sent = producer.Run(seconds); });
  std::printf("%-16s %12.1f %14s %10llu %9s %10s %8s %12s\n", "baseline", baseline, "-",
              static_cast<unsigned long long>(sent), "-", "-", "-",
              container ? std::to_string(container->image_dds_writes()).c_str() : "-");
  std::stringstream list(compressions);
  std::string c;
  while (std::getline(list, c, ',')) for (const std::string& path : path_list) {
    magpie::recording::RecorderOptions o;
    o.output = out + "/magpie_eval_recorder_" + std::to_string(getpid()) + "_" + c + "_" + path + ".mcap";
    o.domain_id = domain;
    if (path == "tap") o.tap_context = container->context();
    const std::string run = path_list.size() > 1 || path == "tap" ? c + " " + path : c;
    const uint64_t images_before = container ? container->image_dds_writes() : 0;
    // "<compression>-nocrc": the same without chunk CRCs (what the CRC costs).
    const bool nocrc = c.size() > 6 && c.compare(c.size() - 6, 6, "-nocrc") == 0;
    o.compression = nocrc ? c.substr(0, c.size() - 6) : c;
    o.crc = !nocrc;
    auto recorder = magpie::recording::Recorder::Create(o, &error);
    if (!recorder || !recorder->Start(&error)) {
      std::fprintf(stderr, "magpie_eval_recorder: %s\n", error.c_str());
      return 1;
    }
    // Discovery first (not measured): the recorder subscribes to the three topics (or knows
    // they come through the tap).
    std::string missing;
    if (!recorder->WaitForTopics({"rt/mav1/camera/image_raw", "rt/mav1/imu", "rt/mav1/odometry"},
                                 5.0, &missing)) {
      std::fprintf(stderr, "magpie_eval_recorder: not subscribed: %s\n", missing.c_str());
      return 1;
    }
    const double cpu = measure([&] {
      producer.Run(seconds);
      recorder->Stop(&error);  // drains the queue: its writing is part of the cost
    });
    const auto s = recorder->stats();
    const double raw_mb = producer.raw_mb_per_s() * seconds;
    std::printf("%-16s %12.1f %14.1f %10llu %9llu %10.1f %8.2f %12s\n", run.c_str(), cpu,
                cpu - baseline, static_cast<unsigned long long>(s.recorded),
                static_cast<unsigned long long>(s.dropped), 1e-6 * s.bytes,
                s.bytes > 0 ? raw_mb / (1e-6 * s.bytes) : 0.0,
                container ? std::to_string(container->image_dds_writes() - images_before).c_str() : "-");
    std::filesystem::remove(o.output);
  }
  return 0;
}
