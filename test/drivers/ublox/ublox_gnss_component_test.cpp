// The u-blox driver reading the emulator's pty: in a container loaded from YAML with the
// magpie_ublox_gnss plugin (RTK float -> fixed, covariance, stamps, injected corruption and the
// counters it logs), its start-up errors, and built directly (reconnect after a hang-up, no-fix
// epochs, NAV-PVT-only configuration). Waits are condition waits with timeouts; the only pacing
// is the emulator's, as a receiver's.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../../runtime/test_util.hpp"
#include "magpie/runtime/container.hpp"
#include "magpie/runtime/context.hpp"
#include "magpie/runtime/executor.hpp"
#include "magpie/runtime/msg_convert.hpp"
#include "magpie/ublox/ublox_gnss_component.hpp"
#include "sensor_msgs/msg/nav_sat_fix.hpp"
#include "ublox_emulator.hpp"

namespace magpie::ublox {
namespace {

namespace rt = magpie::runtime;
using testing::Injection;
using testing::RtkMode;
using testing::UbloxEmulator;

constexpr double kWait = 10.0;  // s: generous, for a loaded machine; never reached when it works

struct Sample {
  sensor_msgs::msg::NavSatFix fix;
  int64_t received_ns = 0;
};

// The shipped QoS profiles plus "probe": a best-effort reader keeping 100 samples, so that the
// test's subscriber misses none when the driver publishes two epochs back to back (the
// "sensor" reader keeps one: state_estimation then takes the newer).
// Written once per process: Fast DDS keeps profiles by name, a second file with the same names
// is refused.
std::string QosWithProbe() {
  static const rt::testing::TempDir dir;
  static const std::string path = [] {
    std::ifstream in(rt::testing::QosFile());
    std::string xml((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::string probe =
        "    <data_reader profile_name=\"probe\">\n"
        "      <topic><historyQos><kind>KEEP_LAST</kind><depth>100</depth></historyQos></topic>\n"
        "      <qos><reliability><kind>BEST_EFFORT</kind></reliability>"
        "<durability><kind>VOLATILE</kind></durability></qos>\n"
        "    </data_reader>\n";
    xml.insert(xml.find("  </profiles>"), probe);
    return dir.Write("qos_profiles.xml", xml);
  }();
  return path;
}

// Plays state_estimation: records rt/<agent>/gnss/fix.
class Probe : public rt::Component {
 public:
  std::vector<Sample> samples() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return samples_;
  }
  // Waits until at least `n` samples arrived; false on timeout.
  bool WaitFor(size_t n, double timeout_s = kWait) {
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_for(lock, std::chrono::duration<double>(timeout_s), [&] { return samples_.size() >= n; });
  }

 protected:
  rt::CallbackReturn OnConfigure() override {
    sub_ = CreateSubscription<sensor_msgs::msg::NavSatFix>(
        AgentTopic("gnss/fix"), "probe", [this](const sensor_msgs::msg::NavSatFix& m) {
          std::lock_guard<std::mutex> lock(mutex_);
          samples_.push_back({m, NowNs()});
          cv_.notify_all();
        });
    return rt::CallbackReturn::kSuccess;
  }

 private:
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<Sample> samples_;
  std::shared_ptr<rt::Subscription<sensor_msgs::msg::NavSatFix>> sub_;
};

// The executor spinning on its own thread, as magpie_container's main thread does.
class Spinner {
 public:
  explicit Spinner(rt::Executor& e) : executor_(e), thread_([this] { executor_.Spin(); }) {}
  ~Spinner() { Stop(); }
  void Stop() {
    if (!thread_.joinable()) return;
    executor_.Shutdown();
    thread_.join();
    executor_.ResetShutdown();
  }

 private:
  rt::Executor& executor_;
  std::thread thread_;
};

// Everything written to stderr (the component's log) between construction and Finish().
class StderrCapture {
 public:
  explicit StderrCapture(std::string path) : path_(std::move(path)) {
    std::fflush(stderr);
    saved_ = ::dup(2);
    const int fd = ::open(path_.c_str(), O_CREAT | O_TRUNC | O_WRONLY, 0644);
    ::dup2(fd, 2);
    ::close(fd);
  }
  std::string Finish() {
    std::fflush(stderr);
    ::dup2(saved_, 2);
    ::close(saved_);
    std::ifstream in(path_);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }

 private:
  std::string path_;
  int saved_ = -1;
};

// "key=123" in a log line.
long long Field(const std::string& text, const std::string& key) {
  const size_t at = text.find(" " + key + "=");
  if (at == std::string::npos) return -1;
  return std::stoll(text.substr(at + key.size() + 2));
}

std::string Config(int domain, const std::string& parameters) {
  return "agent_id: mav1\ndomain_id: " + std::to_string(domain) + "\nqos_profiles: " + QosWithProbe() +
         "\nplugin_path: [" + rt::testing::BinaryDir() + "/lib]\ncomponents:\n  gnss:\n    plugin: magpie_ublox_gnss\n"
         "    parameters: " + parameters + "\n";
}

std::unique_ptr<rt::Container> MakeContainer(const rt::testing::TempDir& dir, rt::Executor& executor,
                                             const std::string& parameters, std::string* error) {
  rt::ContainerConfig config;
  if (!rt::LoadContainerConfig(dir.Write("gnss.yaml", Config(rt::testing::UniqueDomain(0), parameters)), &config,
                               error)) {
    return nullptr;
  }
  return rt::Container::Create(config, executor, error);
}

double SigmaH(const sensor_msgs::msg::NavSatFix& m) {
  return std::sqrt(std::max(m.position_covariance()[0], m.position_covariance()[4]));
}

// --- In a container, from YAML, with the plugin -----------------------------------------------

TEST(UbloxGnssComponent, PublishesRtkFloatThenFixedAndSurvivesCorruptionInAContainer) {
  testing::EmulatorOptions eo;
  eo.rate_hz = 20.0;
  eo.script = {{0, RtkMode::kFloat}, {6, RtkMode::kFixed}};
  UbloxEmulator emulator(eo);
  rt::testing::TempDir dir;
  rt::WallClock clock;
  rt::Executor executor(clock);
  std::string error;
  auto container = MakeContainer(dir, executor, "{device: " + emulator.device() + ", rate_hz: 20}", &error);
  ASSERT_NE(container, nullptr) << error;

  // Configure sent one CFG-VALSET with the rates and UART1 outputs, acknowledged.
  const testing::EmulatorCounters configured = emulator.counters();
  EXPECT_EQ(configured.valsets, 1u);
  EXPECT_EQ(configured.acks, 1u);
  const Valset expected_valset = RateConfiguration(ReceiverPort::kUart1, 50, true, true);
  EXPECT_EQ(configured.last_valset, expected_valset);

  Probe probe;
  probe.Bind(container->context(), "probe");
  ASSERT_TRUE(probe.Configure(&error)) << error;
  ASSERT_TRUE(probe.Activate(&error)) << error;
  Spinner spinner(executor);

  // Epoch by epoch: float for 6 epochs, then fixed; each NavSatFix as the simulator's.
  for (int i = 0; i < 12; ++i) {
    const int64_t sent_ns = clock.NowNs();
    emulator.SendEpoch(i);
    ASSERT_TRUE(probe.WaitFor(static_cast<size_t>(i) + 1)) << "epoch " << i;
    const Sample s = probe.samples()[static_cast<size_t>(i)];
    const auto& m = s.fix;
    EXPECT_EQ(m.header().frame_id(), "mav1/gnss");
    const int64_t stamp = rt::StampNs(m.header().stamp());
    EXPECT_GE(stamp, sent_ns) << "stamped before the bytes were written";
    EXPECT_LE(stamp, s.received_ns);
    EXPECT_EQ(m.status().status(), sensor_msgs::msg::NavSatStatus_Constants::STATUS_GBAS_FIX) << i;
    EXPECT_EQ(m.status().service(), sensor_msgs::msg::NavSatStatus_Constants::SERVICE_GPS);
    EXPECT_NEAR(m.latitude(), emulator.LatitudeDeg(i), 1e-12);
    EXPECT_NEAR(m.longitude(), emulator.LongitudeDeg(i), 1e-12);
    EXPECT_NEAR(m.altitude(), emulator.HeightM(i), 1e-9);
    EXPECT_EQ(m.position_covariance_type(), sensor_msgs::msg::NavSatFix_Constants::COVARIANCE_TYPE_DIAGONAL_KNOWN);
    const auto acc = testing::AccuracyOf(emulator.ModeOf(i));
    const double h = (acc.h_acc_mm * 10 + 3) * 1e-4, v = (acc.v_acc_mm * 10 + 7) * 1e-4;  // NAV-HPPOSLLH's
    EXPECT_NEAR(m.position_covariance()[0], h * h, 1e-15);
    EXPECT_NEAR(m.position_covariance()[4], h * h, 1e-15);
    EXPECT_NEAR(m.position_covariance()[8], v * v, 1e-15);
    EXPECT_EQ(m.position_covariance()[1], 0.0);
    // state_estimation tells float (sigma_h > rtk_float_sigma_m = 0.1 m) from fixed.
    EXPECT_EQ(SigmaH(m) > 0.1, i < 6) << "epoch " << i << " sigma_h " << SigmaH(m);
  }

  // Paced at 20 Hz with one corrupted NAV-PVT, one corrupted NAV-HPPOSLLH, one NAV-PVT cut
  // short and 37 bytes of garbage: no NavSatFix for the two lost NAV-PVT, one from NAV-PVT
  // alone, the rest as before.
  const std::map<int, Injection> injections = {{15, {Injection::kCorruptPvt, 0}},
                                               {20, {Injection::kCorruptHppos, 0}},
                                               {25, {Injection::kTruncatePvt, 0}},
                                               {30, {Injection::kGarbage, 37}}};
  emulator.StartStream(12, 30, injections);
  ASSERT_TRUE(emulator.WaitStreamDone(kWait));
  ASSERT_TRUE(probe.WaitFor(12 + 30 - 2));
  const std::vector<Sample> all = probe.samples();
  EXPECT_EQ(all.size(), 40u);
  size_t k = 12;
  for (int i = 12; i < 42 && k < all.size(); ++i) {
    if (i == 15 || i == 25) continue;
    const auto& m = all[k++].fix;
    const double tolerance = i == 20 ? 1e-7 : 1e-12;  // NAV-PVT alone: 1e-7 deg
    EXPECT_NEAR(m.latitude(), emulator.LatitudeDeg(i), tolerance) << "epoch " << i;
    EXPECT_NEAR(m.longitude(), emulator.LongitudeDeg(i), tolerance) << "epoch " << i;
    EXPECT_LT(SigmaH(m), 0.1) << "epoch " << i;
    EXPECT_TRUE(std::isfinite(m.latitude()) && std::isfinite(m.position_covariance()[8]));
  }

  spinner.Stop();
  probe.Shutdown();
  StderrCapture capture(dir.path() + "/stderr.txt");
  container->Shutdown();
  const std::string log = capture.Finish();
  const size_t line_at = log.find("counters for " + emulator.device());
  ASSERT_NE(line_at, std::string::npos) << log;
  const std::string line = log.substr(line_at, log.find('\n', line_at) - line_at);
  const testing::EmulatorCounters e = emulator.counters();
  EXPECT_EQ(e.checksum_errors, 2u);
  EXPECT_EQ(e.truncated_frames, 1u);
  EXPECT_EQ(e.discarded_bytes, 100u + 44u + 50u + 37u);
  EXPECT_EQ(Field(line, "checksum_errors"), static_cast<long long>(e.checksum_errors)) << line;
  EXPECT_EQ(Field(line, "truncated_frames"), static_cast<long long>(e.truncated_frames)) << line;
  EXPECT_EQ(Field(line, "discarded_bytes"), static_cast<long long>(e.discarded_bytes)) << line;
  EXPECT_EQ(Field(line, "resyncs"), static_cast<long long>(e.resyncs)) << line;
  EXPECT_EQ(Field(line, "oversize_frames"), 0) << line;
  EXPECT_EQ(Field(line, "published"), 40) << line;
  EXPECT_EQ(Field(line, "epochs"), 40) << line;
  EXPECT_EQ(Field(line, "pvt_only"), 1) << line;
  EXPECT_EQ(Field(line, "orphan_hpposllh"), 2) << line;
  EXPECT_EQ(Field(line, "rejected_messages"), 0) << line;
  EXPECT_EQ(Field(line, "bytes"), static_cast<long long>(e.bytes - 10)) << line;  // all but the ACK
  std::printf("%s\n", line.c_str());
}

TEST(UbloxGnssComponent, AMissingDeviceIsAnErrorNamingIt) {
  rt::testing::TempDir dir;
  rt::WallClock clock;
  rt::Executor executor(clock);
  std::string error;
  EXPECT_EQ(MakeContainer(dir, executor, "{device: /dev/ttyMAGPIE_none}", &error), nullptr);
  EXPECT_NE(error.find("components.gnss"), std::string::npos) << error;
  EXPECT_NE(error.find("device: cannot open device '/dev/ttyMAGPIE_none': No such file or directory"),
            std::string::npos)
      << error;
  EXPECT_NE(error.find("expected the receiver's serial device"), std::string::npos) << error;
  // Not a serial port at all.
  EXPECT_EQ(MakeContainer(dir, executor, "{device: " + dir.Write("plain_file", "x") + "}", &error), nullptr);
  EXPECT_NE(error.find("is not a serial port"), std::string::npos) << error;
}

TEST(UbloxGnssComponent, NoAckOrANakIsAnErrorNamingTheDevice) {
  rt::testing::TempDir dir;
  rt::WallClock clock;
  rt::Executor executor(clock);
  std::string error;
  {
    testing::EmulatorOptions eo;
    eo.answer_valset = false;
    UbloxEmulator silent(eo);
    EXPECT_EQ(MakeContainer(dir, executor,
                            "{device: " + silent.device() + ", ack_timeout_s: 0.2, config_attempts: 2, baud_rate: 115200}",
                            &error),
              nullptr);
    EXPECT_NE(error.find("no ACK for CFG-VALSET from '" + silent.device() + "' in 2 attempt(s) of 0.2 s at 115200 Bd"),
              std::string::npos)
        << error;
    EXPECT_NE(error.find("check baud_rate, receiver_port (uart1)"), std::string::npos) << error;
    EXPECT_TRUE(silent.WaitValsets(2, kWait));
  }
  {
    testing::EmulatorOptions eo;
    eo.nak = true;
    UbloxEmulator refusing(eo);
    EXPECT_EQ(MakeContainer(dir, executor, "{device: " + refusing.device() + "}", &error), nullptr);
    EXPECT_NE(error.find("receiver on '" + refusing.device() + "' rejected CFG-VALSET (ACK-NAK)"), std::string::npos)
        << error;
    EXPECT_NE(error.find("configure_receiver: false"), std::string::npos) << error;
  }
  {
    // configure_receiver: false uses the receiver as it is: no CFG-VALSET at all.
    testing::EmulatorOptions eo;
    eo.answer_valset = false;
    UbloxEmulator preconfigured(eo);
    auto container = MakeContainer(dir, executor, "{device: " + preconfigured.device() + ", configure_receiver: false}",
                                   &error);
    EXPECT_NE(container, nullptr) << error;
    EXPECT_EQ(preconfigured.counters().valsets, 0u);
  }
}

TEST(UbloxGnssComponent, BadParametersAreErrorsNamingThem) {
  UbloxEmulator emulator;
  rt::testing::TempDir dir;
  rt::WallClock clock;
  rt::Executor executor(clock);
  const std::pair<std::string, std::string> cases[] = {
      {"baud_rate: 12345", "baud_rate: expected one of 4800, 9600, 19200, 38400, 57600, 115200, 230400, 460800 or 921600 Bd, got 12345"},
      {"receiver_port: spi", "receiver_port"},
      {"rate_hz: 100", "rate_hz"},
      {"ack_timeout_s: 0", "ack_timeout_s"},
      {"device: ''", "device: expected the receiver's serial device"},
      {"float_min_sigma_m: -1", "float_min_sigma_m"},
  };
  for (const auto& [param, expected] : cases) {
    std::string error;
    const std::string params = param.rfind("device", 0) == 0 ? "{" + param + "}"
                                                              : "{device: " + emulator.device() + ", " + param + "}";
    EXPECT_EQ(MakeContainer(dir, executor, params, &error), nullptr) << param;
    EXPECT_NE(error.find(expected), std::string::npos) << param << " -> " << error;
  }
}

// --- Built directly: counters() ---------------------------------------------------------------

class UbloxGnssDirect : public ::testing::Test {
 protected:
  void Start(const std::map<std::string, std::string>& parameters) {
    std::string error;
    context_ = rt::Context::Create({"mav1", rt::testing::UniqueDomain(1), QosWithProbe()}, executor_, &error);
    ASSERT_TRUE(context_) << error;
    rt::GivenParameters given;
    for (const auto& [k, v] : parameters) given[k] = rt::GivenValue{false, v, {}, "test: gnss." + k};
    gnss_.Bind(*context_, "gnss", given);
    ASSERT_TRUE(gnss_.Configure(&error)) << error;
    ASSERT_TRUE(gnss_.Activate(&error)) << error;
    probe_.Bind(*context_, "probe");
    ASSERT_TRUE(probe_.Configure(&error)) << error;
    ASSERT_TRUE(probe_.Activate(&error)) << error;
    spinner_ = std::make_unique<Spinner>(executor_);
  }
  void TearDown() override {
    spinner_.reset();
    probe_.Shutdown();
    gnss_.Shutdown();
    emulator_.reset();  // after the driver: no hang-up to report
  }
  UbloxEmulator& Emulate(testing::EmulatorOptions options = {}) {
    emulator_ = std::make_unique<UbloxEmulator>(options);
    return *emulator_;
  }

  rt::testing::TempDir dir_;
  rt::WallClock clock_;
  rt::Executor executor_{clock_};
  std::unique_ptr<rt::Context> context_;
  UbloxGnssComponent gnss_;
  Probe probe_;
  std::unique_ptr<Spinner> spinner_;
  std::unique_ptr<UbloxEmulator> emulator_;
};

TEST_F(UbloxGnssDirect, ReopensAndReconfiguresAfterTheDeviceHangsUp) {
  rt::testing::TempDir dir;
  const std::string link = dir.path() + "/gnss";  // as a udev rule's /dev/gnss0
  auto first = std::make_unique<UbloxEmulator>();
  ASSERT_EQ(::symlink(first->device().c_str(), link.c_str()), 0);
  Start({{"device", link}, {"reopen_interval_s", "0.05"}});
  for (int i = 0; i < 3; ++i) {
    first->SendEpoch(i);
    ASSERT_TRUE(probe_.WaitFor(static_cast<size_t>(i) + 1));
  }
  first->Close();  // unplugged
  first.reset();
  UbloxEmulator& second = Emulate();  // plugged in again (a new pty)
  const std::string tmp = link + ".new";
  ASSERT_EQ(::symlink(second.device().c_str(), tmp.c_str()), 0);
  ASSERT_EQ(::rename(tmp.c_str(), link.c_str()), 0);
  ASSERT_TRUE(second.WaitValsets(1, kWait)) << "not reconfigured";
  // The receiver streams on (what arrives with the ACK belongs to the configuration and is not
  // published): the driver's samples resume.
  second.StartStream(3, 100);
  ASSERT_TRUE(probe_.WaitFor(6));
  const auto s = probe_.samples();
  int next = 3;
  for (size_t k = 3; k < s.size(); ++k) {
    while (next < 103 && std::fabs(s[k].fix.latitude() - second.LatitudeDeg(next)) > 1e-12) ++next;
    EXPECT_LT(next, 103) << "sample " << k << " is none of the new receiver's epochs, in order";
  }
  const UbloxGnssCounters c = gnss_.counters();
  EXPECT_EQ(c.device_errors, 1u);
  EXPECT_EQ(c.reconnects, 1u);
  EXPECT_GE(c.published, 6u);
  EXPECT_EQ(c.stream.parser.broken(), 0u);
}

TEST_F(UbloxGnssDirect, NoFixEpochsArePublishedOnlyWhenAsked) {
  testing::EmulatorOptions eo;
  eo.script = {{0, RtkMode::kFixed}, {2, RtkMode::kNoFix}, {4, RtkMode::kSingle}, {5, RtkMode::kFixed}};
  UbloxEmulator& emulator = Emulate(eo);
  Start({{"device", emulator.device()}, {"publish_no_fix", "true"}});
  for (int i = 0; i < 6; ++i) {
    emulator.SendEpoch(i);
    ASSERT_TRUE(probe_.WaitFor(static_cast<size_t>(i) + 1)) << i;
  }
  const auto s = probe_.samples();
  namespace S = sensor_msgs::msg::NavSatStatus_Constants;
  const int8_t expected[] = {S::STATUS_GBAS_FIX, S::STATUS_GBAS_FIX, S::STATUS_NO_FIX,
                             S::STATUS_NO_FIX,   S::STATUS_FIX,      S::STATUS_GBAS_FIX};
  for (int i = 0; i < 6; ++i) EXPECT_EQ(s[static_cast<size_t>(i)].fix.status().status(), expected[i]) << i;
  EXPECT_EQ(s[2].fix.position_covariance_type(), sensor_msgs::msg::NavSatFix_Constants::COVARIANCE_TYPE_UNKNOWN);
  EXPECT_NEAR(s[4].fix.position_covariance()[0], 1.5003 * 1.5003, 1e-9);  // single point: 1.5003 m
  EXPECT_EQ(gnss_.counters().no_fix, 2u);
}

TEST_F(UbloxGnssDirect, NoFixEpochsAreNotPublishedByDefault) {
  testing::EmulatorOptions eo;
  eo.script = {{0, RtkMode::kFixed}, {1, RtkMode::kNoFix}, {3, RtkMode::kFixed}};
  UbloxEmulator& emulator = Emulate(eo);
  Start({{"device", emulator.device()}});
  for (int i = 0; i < 4; ++i) emulator.SendEpoch(i);  // one burst
  ASSERT_TRUE(probe_.WaitFor(2));
  emulator.SendEpoch(4);
  ASSERT_TRUE(probe_.WaitFor(3));
  const auto s = probe_.samples();
  EXPECT_EQ(s.size(), 3u);
  EXPECT_NEAR(s[1].fix.latitude(), emulator.LatitudeDeg(3), 1e-12);  // 1 and 2: nothing, as the simulator
  EXPECT_EQ(gnss_.counters().no_fix, 2u);
  EXPECT_EQ(gnss_.counters().published, 3u);
}

TEST_F(UbloxGnssDirect, NavPvtOnlyWhenHighPrecisionIsOff) {
  testing::EmulatorOptions eo;
  eo.high_precision = false;
  UbloxEmulator& emulator = Emulate(eo);
  Start({{"device", emulator.device()}, {"high_precision", "false"}, {"receiver_port", "usb"}, {"rate_hz", "5"}});
  EXPECT_EQ(emulator.counters().last_valset, RateConfiguration(ReceiverPort::kUsb, 200, false, true));
  for (int i = 0; i < 8; ++i) {
    emulator.SendEpoch(i);
    ASSERT_TRUE(probe_.WaitFor(static_cast<size_t>(i) + 1)) << i;
    const auto& m = probe_.samples().back().fix;
    EXPECT_NEAR(m.latitude(), emulator.LatitudeDeg(i), 0.6e-7);
    const double h = testing::AccuracyOf(emulator.ModeOf(i)).h_acc_mm * 1e-3;  // NAV-PVT's mm
    EXPECT_NEAR(m.position_covariance()[0], h * h, 1e-12) << i;
  }
  const UbloxGnssCounters c = gnss_.counters();
  EXPECT_EQ(c.stream.assembler.pvt_only, 0u);  // not missing: not expected
  EXPECT_EQ(c.published, 8u);
  EXPECT_GT(c.latency_count, 0u);
  std::printf("arrival -> publish over the pty: mean %.1f us, max %.1f us (%llu epochs)\n",
              static_cast<double>(c.latency_sum_ns) / static_cast<double>(c.latency_count) * 1e-3,
              static_cast<double>(c.latency_max_ns) * 1e-3, static_cast<unsigned long long>(c.latency_count));
}

}  // namespace
}  // namespace magpie::ublox
