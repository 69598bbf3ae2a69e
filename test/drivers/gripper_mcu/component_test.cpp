// The gripper MCU driver (plugin magpie_gripper_mcu) in a container made from YAML, talking to
// the emulated MCU firmware over a pty, on the wall clock. A probe component in the same
// participant plays the gripper component: it publishes gripper/pulse and records gripper/raw.
// Every wait is a condition wait with a timeout (no sleeps); the executor spins on its own thread.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <stdlib.h>
#include <termios.h>
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "../../runtime/test_util.hpp"
#include "magpie/runtime/component.hpp"
#include "magpie/runtime/container.hpp"
#include "magpie/runtime/context.hpp"
#include "magpie/runtime/executor.hpp"
#include "magpie_msgs/msg/gripper_command.hpp"
#include "magpie_msgs/msg/gripper_state.hpp"
#include "pty_mcu.hpp"

namespace magpie::gripper_mcu {
namespace {

namespace rt = magpie::runtime;
using testing::FirmwareOptions;
using testing::LinkFaults;
using testing::McuSnapshot;
using testing::PtyMcu;
namespace cmd = magpie_msgs::msg::GripperCommand_Constants;
namespace mag = magpie_msgs::msg::GripperState_Constants;

int64_t StampNs(const builtin_interfaces::msg::Time& t) {
  return static_cast<int64_t>(t.sec()) * rt::kNsPerS + t.nanosec();
}

struct Received {
  magpie_msgs::msg::GripperState msg;
  int64_t rx_ns = 0;  // wall clock in the probe's callback
};

// The gripper component's side of the two topics.
class Probe : public rt::Component {
public:
  void Pulse(uint8_t action) {
    magpie_msgs::msg::GripperCommand c;
    c.header().frame_id(agent_id() + "/gripper");
    c.action(action);
    ASSERT_TRUE(pulse_->Publish(c));
  }
  // Waits until pred(all received) or timeout_s.
  bool WaitFor(const std::function<bool(const std::vector<Received>&)>& pred, double timeout_s) {
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_for(lock, std::chrono::duration<double>(timeout_s), [&] { return pred(raw_); });
  }
  std::vector<Received> raw() {
    std::lock_guard<std::mutex> lock(mutex_);
    return raw_;
  }

protected:
  rt::CallbackReturn OnConfigure() override {
    pulse_ =
        CreatePublisher<magpie_msgs::msg::GripperCommand>(AgentTopic("gripper/pulse"), "command");
    raw_sub_ = CreateSubscription<magpie_msgs::msg::GripperState>(
        AgentTopic("gripper/raw"), "sensor", [this](const magpie_msgs::msg::GripperState& m) {
          const int64_t now = NowNs();
          {
            std::lock_guard<std::mutex> lock(mutex_);
            raw_.push_back({m, now});
          }
          cv_.notify_all();
        });
    return rt::CallbackReturn::kSuccess;
  }

private:
  std::shared_ptr<rt::Publisher<magpie_msgs::msg::GripperCommand>> pulse_;
  std::shared_ptr<rt::Subscription<magpie_msgs::msg::GripperState>> raw_sub_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<Received> raw_;
};

std::string Config(int domain, const std::string& parameters) {
  return "agent_id: mav1\ndomain_id: " + std::to_string(domain) +
         "\nqos_profiles: " + rt::testing::QosFile() + "\nplugin_path: [" +
         rt::testing::BinaryDir() +
         "/lib]\ncomponents:\n  gripper_mcu:\n    plugin: magpie_gripper_mcu\n    parameters: " +
         parameters + "\n";
}

// A container with the driver on `device`, the probe, and the executor spinning on a thread.
class Rig {
public:
  Rig(const std::string& device, const std::string& extra = "") {
    const std::string params = "{device: " + device + ", baud: 115200" + extra + "}";
    std::string error;
    EXPECT_TRUE(rt::LoadContainerConfig(
        dir_.Write("c.yaml", Config(rt::testing::UniqueDomain(), params)), &config_, &error))
        << error;
    container_ = rt::Container::Create(config_, executor_, &error);
    EXPECT_NE(container_, nullptr) << error;
    if (!container_) return;
    probe_.Bind(container_->context(), "probe");
    EXPECT_TRUE(probe_.Configure(&error)) << error;
    EXPECT_TRUE(probe_.Activate(&error)) << error;
    spin_ = std::thread([this] { executor_.Spin(); });
  }
  ~Rig() {
    executor_.Shutdown();
    if (spin_.joinable()) spin_.join();
    probe_.Shutdown();
    if (container_) container_->Shutdown();
  }
  bool ok() const { return container_ != nullptr; }
  Probe& probe() { return probe_; }

private:
  rt::testing::TempDir dir_;
  rt::WallClock clock_;
  rt::Executor executor_{clock_};
  rt::ContainerConfig config_;
  std::unique_ptr<rt::Container> container_;
  Probe probe_;
  std::thread spin_;
};

// The error Container::Create gives for `params` (empty if it succeeded).
std::string CreateError(const std::string& params) {
  rt::testing::TempDir dir;
  rt::WallClock clock;
  rt::Executor executor(clock);
  rt::ContainerConfig config;
  std::string error;
  EXPECT_TRUE(rt::LoadContainerConfig(
      dir.Write("c.yaml", Config(rt::testing::UniqueDomain(1), params)), &config, &error))
      << error;
  auto container = rt::Container::Create(config, executor, &error);
  if (container) {
    container->Shutdown();
    return "";
  }
  return error;
}

bool HasMagnet(const std::vector<Received>& raw, uint8_t magnet, size_t from = 0) {
  for (size_t i = from; i < raw.size(); ++i) {
    if (raw[i].msg.magnet() == magnet) return true;
  }
  return false;
}

TEST(GripperMcuComponent, MagnetizeSwitchesTheEmulatedEpmAndRawReportsIt) {
  PtyMcu mcu;
  ASSERT_TRUE(mcu.ok()) << mcu.error();
  Rig rig(mcu.device());
  ASSERT_TRUE(rig.ok());
  Probe& probe = rig.probe();
  // Streaming at 50 Hz, magnet off, 0.5 mT on every sensor, exactly as the simulator's fields.
  ASSERT_TRUE(probe.WaitFor([](const auto& r) { return r.size() >= 10; }, 2.0));
  {
    const Received& r = probe.raw().back();
    EXPECT_EQ(r.msg.magnet(), mag::MAGNET_OFF);
    for (float h : r.msg.hall()) EXPECT_FLOAT_EQ(h, 0.5f);
    EXPECT_FALSE(r.msg.contact());
    EXPECT_EQ(r.msg.hall_contacts(), 0);
    EXPECT_EQ(r.msg.header().frame_id(), "mav1/gripper");
  }

  probe.Pulse(cmd::ACTION_MAGNETIZE);
  ASSERT_TRUE(mcu.WaitFor([](const McuSnapshot& s) { return s.magnet == MagnetState::kOn; }, 2.0));
  const size_t before = probe.raw().size();
  ASSERT_TRUE(probe.WaitFor(
      [&](const auto& r) { return r.size() > before && r.back().msg.magnet() == mag::MAGNET_ON; },
      2.0));
  for (float h : probe.raw().back().msg.hall()) EXPECT_FLOAT_EQ(h, 12.0f);

  // A disc on the face: the ON readings drop by 6 mT.
  mcu.SetContact(true);
  ASSERT_TRUE(probe.WaitFor(
      [](const auto& r) { return std::abs(r.back().msg.hall()[0] - 6.0f) < 1e-4f; }, 2.0));

  // Release: demagnetise (held until 0.2 s after the first pulse's ACK, then sent).
  probe.Pulse(cmd::ACTION_DEMAGNETIZE);
  ASSERT_TRUE(mcu.WaitFor([](const McuSnapshot& s) { return s.magnet == MagnetState::kOff; }, 2.0));
  ASSERT_TRUE(
      probe.WaitFor([](const auto& r) { return r.back().msg.magnet() == mag::MAGNET_OFF; }, 2.0));
  EXPECT_NEAR(probe.raw().back().msg.hall()[2], 0.8f, 1e-4f);

  const McuSnapshot s = mcu.Snapshot();
  ASSERT_EQ(s.fired.size(), 2u);
  EXPECT_EQ(s.fired[0].direction, Direction::kOn);
  EXPECT_EQ(s.fired[1].direction, Direction::kOff);
  EXPECT_EQ(s.fired[0].duration_ms, 20);
  EXPECT_GE(s.fired[1].t_us - s.fired[0].t_us, 200'000);
  EXPECT_EQ(s.firmware.rejected_too_soon, 0u);
  // The switching states were reported on the way.
  const std::vector<Received> raw = probe.raw();
  EXPECT_TRUE(HasMagnet(raw, mag::MAGNET_SWITCHING_ON) || HasMagnet(raw, mag::MAGNET_ON));

  // Stamps: the MCU's reading times on the wall clock, increasing, never after their arrival,
  // a few ms before it at most; 50 Hz.
  for (size_t i = 1; i < raw.size(); ++i) {
    const int64_t stamp = StampNs(raw[i].msg.header().stamp());
    EXPECT_GT(stamp, StampNs(raw[i - 1].msg.header().stamp()));
    EXPECT_LE(stamp, raw[i].rx_ns);
    EXPECT_LT(raw[i].rx_ns - stamp, 50'000'000) << i;
  }
  const double span_s = rt::NsToS(StampNs(raw.back().msg.header().stamp()) -
                                  StampNs(raw.front().msg.header().stamp()));
  EXPECT_NEAR((raw.size() - 1) / span_s, 50.0, 2.5);
}

// Sends `actions` one by one, each as soon as the MCU fired the previous one (so most come "too
// soon" for the 0.2 s spacing and are held), then a barrier pulse on a clean link: pulses go
// one at a time in order, so when the barrier fires every earlier pulse was acknowledged and
// cannot fire again. Returns the fired pulses.
std::vector<testing::FiredPulse> PulseThrough(PtyMcu& mcu, Probe& probe,
                                              const std::vector<uint8_t>& actions) {
  const size_t base = mcu.Snapshot().fired.size();
  for (size_t i = 0; i < actions.size(); ++i) {
    probe.Pulse(actions[i]);
    EXPECT_TRUE(
        mcu.WaitFor([&](const McuSnapshot& s) { return s.fired.size() >= base + i + 1; }, 5.0))
        << "pulse " << i;
  }
  mcu.SetFaults({});
  probe.Pulse(cmd::ACTION_MAGNETIZE);
  EXPECT_TRUE(mcu.WaitFor(
      [&](const McuSnapshot& s) { return s.fired.size() >= base + actions.size() + 1; }, 5.0));
  return mcu.Snapshot().fired;
}

TEST(GripperMcuComponent, TwentyPercentOfFramesLostEachWayEveryPulseExactlyOnce) {
  LinkFaults faults;
  faults.loss_to_host = faults.loss_to_mcu = 0.2;
  faults.duplicate_to_host = faults.duplicate_to_mcu = 0.05;
  faults.corrupt_to_host = faults.corrupt_to_mcu = 0.02;
  faults.seed = 5;
  PtyMcu mcu(FirmwareOptions{}, faults);
  ASSERT_TRUE(mcu.ok()) << mcu.error();
  Rig rig(mcu.device());  // the handshake itself goes through the lossy link
  ASSERT_TRUE(rig.ok());
  // 0.2 s of STATE first: the MCU's pulse capacitor charges for 0.2 s after its power-on, which
  // the driver did not see (it opened the device later), and would answer "too soon".
  ASSERT_TRUE(rig.probe().WaitFor([](const auto& r) { return r.size() >= 8; }, 2.0));
  std::vector<uint8_t> actions;
  for (int i = 0; i < 12; ++i) {
    actions.push_back(i % 3 == 2 ? cmd::ACTION_REMAGNETIZE
                                 : (i % 2 ? cmd::ACTION_DEMAGNETIZE : cmd::ACTION_MAGNETIZE));
  }
  const std::vector<testing::FiredPulse> fired = PulseThrough(mcu, rig.probe(), actions);
  ASSERT_EQ(fired.size(), actions.size() + 1);  // exactly once each, and the barrier
  for (size_t i = 0; i < actions.size(); ++i) {
    EXPECT_EQ(fired[i].direction,
              actions[i] == cmd::ACTION_DEMAGNETIZE ? Direction::kOff : Direction::kOn)
        << i;
    if (i > 0) {
      EXPECT_EQ(fired[i].seq, static_cast<uint16_t>(fired[i - 1].seq + 1));
      EXPECT_GE(fired[i].t_us - fired[i - 1].t_us, 200'000) << i;
    }
  }
  const McuSnapshot s = mcu.Snapshot();
  EXPECT_EQ(s.firmware.rejected_too_soon, 0u);  // the host's spacing always sufficed
  EXPECT_GT(s.pty.lost_to_host + s.pty.lost_from_host, 20u);
  std::printf(
      "20 %% loss: %zu pulses fired once each; frames lost to host %llu, from host %llu; "
      "repeats the MCU answered from memory %llu; PULSE frames received %llu\n",
      actions.size(), static_cast<unsigned long long>(s.pty.lost_to_host),
      static_cast<unsigned long long>(s.pty.lost_from_host),
      static_cast<unsigned long long>(s.firmware.repeated_pulses),
      static_cast<unsigned long long>(s.firmware.pulses));
  // gripper/raw kept flowing through the loss.
  EXPECT_TRUE(rig.probe().WaitFor([](const auto& r) { return r.size() > 50; }, 2.0));
}

TEST(GripperMcuComponent, McuResetMidPulseIsDetectedAndThePulseResent) {
  PtyMcu mcu;
  ASSERT_TRUE(mcu.ok()) << mcu.error();
  Rig rig(mcu.device());
  ASSERT_TRUE(rig.ok());
  mcu.ResetAfterNextPulse();  // fires, then resets before its ACK leaves
  rig.probe().Pulse(cmd::ACTION_MAGNETIZE);
  // BOOT -> HELLO -> the same pulse again.
  ASSERT_TRUE(mcu.WaitFor([](const McuSnapshot& s) { return s.fired.size() == 2; }, 3.0));
  const McuSnapshot s = mcu.Snapshot();
  EXPECT_EQ(s.fired[0].seq, s.fired[1].seq);
  EXPECT_EQ(s.fired[1].direction, Direction::kOn);
  EXPECT_GE(s.firmware.hellos, 2u);
  EXPECT_EQ(s.firmware.boots, 2u);  // power-on and the reset
  ASSERT_TRUE(rig.probe().WaitFor(
      [](const auto& r) { return !r.empty() && r.back().msg.magnet() == mag::MAGNET_ON; }, 2.0));
  // And a reset out of the blue: the driver says HELLO again and STATE resumes.
  const size_t n = rig.probe().raw().size();
  mcu.Reset(ResetCause::kBrownOut);
  ASSERT_TRUE(
      mcu.WaitFor([](const McuSnapshot& m) { return m.firmware.boots == 3 && m.streaming; }, 2.0));
  EXPECT_TRUE(rig.probe().WaitFor([&](const auto& r) { return r.size() > n + 10; }, 2.0));
}

TEST(GripperMcuComponent, MissingDeviceIsAClearErrorNamingIt) {
  const std::string e = CreateError("{device: /dev/magpie-no-such-gripper}");
  EXPECT_NE(e.find("gripper_mcu: configure: device '/dev/magpie-no-such-gripper': cannot open: No "
                   "such file or directory"),
            std::string::npos)
      << e;
  const std::string not_tty = CreateError("{device: /dev/null}");
  EXPECT_NE(not_tty.find("device '/dev/null': not a serial device"), std::string::npos) << not_tty;
}

TEST(GripperMcuComponent, SilentOrIncompatibleMcuIsAClearError) {
  // A pty nobody answers on.
  const int master = ::posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK);
  ASSERT_GE(master, 0);
  ASSERT_EQ(::grantpt(master), 0);
  ASSERT_EQ(::unlockpt(master), 0);
  char name[128];
  ASSERT_EQ(::ptsname_r(master, name, sizeof(name)), 0);
  const std::string e = CreateError(std::string("{device: ") + name + ", hello_timeout_s: 0.3}");
  ::close(master);
  EXPECT_NE(e.find(std::string("device '") + name +
                   "': the MCU did not answer HELLO within 0.3 s at 115200 Bd"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("HELLO sent, 0 bytes received"), std::string::npos) << e;

  FirmwareOptions v2;
  v2.version = 2;
  PtyMcu mcu(v2);
  ASSERT_TRUE(mcu.ok()) << mcu.error();
  const std::string e2 = CreateError("{device: " + mcu.device() + "}");
  EXPECT_NE(
      e2.find("device '" + mcu.device() +
              "': the MCU speaks protocol version 2 (firmware 0x00010002), this driver version 1"),
      std::string::npos)
      << e2;
}

TEST(GripperMcuComponent, BadParametersAreErrorsNamingThem) {
  const std::pair<const char*, const char*> cases[] = {
      {"{}", "device: expected the MCU's serial device (e.g. /dev/ttyACM0), got ''"},
      {"{device: /dev/null, baud: 12345}", "baud: expected one of 9600, 19200"},
      {"{device: /dev/null, baud: 9600, state_rate_hz: 100}",
       "state_rate_hz: 100 Hz needs at least 27500 Bd, baud is 9600"},
      {"{device: /dev/null, state_rate_hz: 5}", "link_timeout_s: expected >= 3 STATE periods"},
      {"{device: /dev/null, ack_timeout_s: 0.5, pulse_expiry_s: 0.4}",
       "pulse_expiry_s: expected > ack_timeout_s"},
      {"{device: /dev/null, min_pulse_interval_s: 0.1}",
       "min_pulse_interval_s: expected a number in [0.2, 10] s, got 0.1"},
      {"{device: /dev/null, pulse_duration_ms: 0}",
       "pulse_duration_ms: expected an integer in [1, 1000] ms"},
  };
  for (const auto& [params, expected] : cases) {
    const std::string e = CreateError(params);
    EXPECT_NE(e.find(expected), std::string::npos) << params << " -> " << e;
  }
}

}  // namespace
}  // namespace magpie::gripper_mcu
