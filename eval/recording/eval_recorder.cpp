// magpie_eval_recorder: what recording costs. One process publishes what one MAV produces (a
// camera image stream plus IMU and odometry at their rates) for --seconds; first without a
// recorder (the baseline), then with the recorder (its own participant, as the magpie_recorder
// component runs in a container) for each compression. Prints per run the process CPU time as a
// share of one core, the recorder's share (run minus baseline), samples recorded and dropped, and
// the bytes written. Figures in docs/results.md ("Flight logs").
//   magpie_eval_recorder [--seconds S] [--camera WxH] [--rate HZ] [--encoding rgb8|mono8]
//                        [--compression LIST] [--out DIR]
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
#include <filesystem>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "magpie/recording/recorder.hpp"
#include "magpie/runtime/domain.hpp"
#include "nav_msgs/msg/odometry.hpp"
#include "sensor_msgs/msg/image.hpp"
#include "sensor_msgs/msg/imu.hpp"

namespace fdds = eprosima::fastdds::dds;

namespace {

double ProcessCpuS() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

// One MAV's sensor traffic: camera at `rate` Hz, IMU at 200 Hz, odometry at 100 Hz, each from
// its own thread at a fixed period, as the drivers and the estimator publish them.
class Producer {
 public:
  Producer(int domain, int width, int height, int channels, double rate)
      : width_(width), height_(height), channels_(channels), rate_(rate) {
    auto* f = fdds::DomainParticipantFactory::get_instance();
    participant_ = f->create_participant(domain, fdds::PARTICIPANT_QOS_DEFAULT);
    pub_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    image_ = Writer("rt/mav1/camera/image_raw", new sensor_msgs::msg::ImagePubSubType());
    imu_ = Writer("rt/mav1/imu", new sensor_msgs::msg::ImuPubSubType());
    odom_ = Writer("rt/mav1/odometry", new nav_msgs::msg::OdometryPubSubType());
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
  ~Producer() {
    participant_->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }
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
    sensor_msgs::msg::Imu imu;
    nav_msgs::msg::Odometry odom;
    std::thread camera([&] { loop(rate_, [&] { image_->write(&frame_); }); });
    std::thread imu_thread([&] { loop(200.0, [&] { imu_->write(&imu); }); });
    std::thread odom_thread([&] { loop(100.0, [&] { odom_->write(&odom); }); });
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
    stop.store(true);
    camera.join();
    imu_thread.join();
    odom_thread.join();
    return sent.load();
  }
  double raw_mb_per_s() const { return 1e-6 * width_ * height_ * channels_ * rate_; }

 private:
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
  int width_, height_, channels_;
  double rate_;
  fdds::DomainParticipant* participant_ = nullptr;
  fdds::Publisher* pub_ = nullptr;
  fdds::DataWriter *image_ = nullptr, *imu_ = nullptr, *odom_ = nullptr;
  sensor_msgs::msg::Image frame_;
};

}  // namespace

int main(int argc, char** argv) {
  double seconds = 10.0, rate = 20.0;
  int width = 2048, height = 1536;
  std::string compressions = "none,lz4,zstd";
  std::string encoding = "rgb8";
  std::string out = std::filesystem::temp_directory_path().string();
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "magpie_eval_recorder: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--seconds") seconds = std::atof(next().c_str());
    else if (a == "--rate") rate = std::atof(next().c_str());
    else if (a == "--camera") {
      if (std::sscanf(next().c_str(), "%dx%d", &width, &height) != 2) return 2;
    } else if (a == "--compression") compressions = next();
    else if (a == "--encoding") encoding = next();
    else if (a == "--out") out = next();
    else {
      std::fprintf(stderr, "usage: magpie_eval_recorder [--seconds S] [--camera WxH] [--rate HZ] "
                           "[--encoding rgb8|mono8] [--compression none,lz4,zstd,none-nocrc,...] [--out DIR]\n");
      return 2;
    }
  }
  if (!(seconds > 0) || !(rate > 0) || width <= 0 || height <= 0 ||
      (encoding != "rgb8" && encoding != "mono8")) {
    std::fprintf(stderr, "magpie_eval_recorder: expected positive --seconds, --rate and --camera\n");
    return 2;
  }
  std::string error;
  const int domain = magpie::runtime::ReserveLocalDomain(0, &error);
  if (domain < 0) {
    std::fprintf(stderr, "magpie_eval_recorder: %s\n", error.c_str());
    return 1;
  }
  Producer producer(domain, width, height, encoding == "mono8" ? 1 : 3, rate);
  std::printf("one MAV: %dx%d %s at %.0f Hz (%.1f MB/s raw) + IMU 200 Hz + odometry 100 Hz, "
              "%.0f s per run, %u cores\n", width, height, encoding.c_str(), rate, producer.raw_mb_per_s(), seconds,
              std::thread::hardware_concurrency());
  std::printf("%-10s %12s %14s %10s %9s %10s %8s\n", "run", "cpu_%_core", "recorder_%", "recorded",
              "dropped", "MB_written", "ratio");
  auto measure = [&](auto&& body) {
    const double c0 = ProcessCpuS();
    const auto w0 = std::chrono::steady_clock::now();
    body();
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    return 100.0 * (ProcessCpuS() - c0) / wall;
  };
  uint64_t sent = 0;
  const double baseline = measure([&] { sent = producer.Run(seconds); });
  std::printf("%-10s %12.1f %14s %10llu %9s %10s %8s\n", "baseline", baseline, "-",
              static_cast<unsigned long long>(sent), "-", "-", "-");
  std::stringstream list(compressions);
  std::string c;
  while (std::getline(list, c, ',')) {
    magpie::recording::RecorderOptions o;
    o.output = out + "/magpie_eval_recorder_" + std::to_string(getpid()) + "_" + c + ".mcap";
    o.domain_id = domain;
    // "<compression>-nocrc": the same without chunk CRCs (what the CRC costs).
    const bool nocrc = c.size() > 6 && c.compare(c.size() - 6, 6, "-nocrc") == 0;
    o.compression = nocrc ? c.substr(0, c.size() - 6) : c;
    o.crc = !nocrc;
    auto recorder = magpie::recording::Recorder::Create(o, &error);
    if (!recorder || !recorder->Start(&error)) {
      std::fprintf(stderr, "magpie_eval_recorder: %s\n", error.c_str());
      return 1;
    }
    // Discovery first (not measured): the recorder subscribes to the three topics.
    for (int k = 0; k < 500 && recorder->subscribed() < 3; ++k) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    const double cpu = measure([&] {
      producer.Run(seconds);
      recorder->Stop(&error);  // drains the queue: its writing is part of the cost
    });
    const auto s = recorder->stats();
    const double raw_mb = producer.raw_mb_per_s() * seconds;
    std::printf("%-10s %12.1f %14.1f %10llu %9llu %10.1f %8.2f\n", c.c_str(), cpu, cpu - baseline,
                static_cast<unsigned long long>(s.recorded), static_cast<unsigned long long>(s.dropped),
                1e-6 * s.bytes, s.bytes > 0 ? raw_mb / (1e-6 * s.bytes) : 0.0);
    std::filesystem::remove(o.output);
  }
  return 0;
}
