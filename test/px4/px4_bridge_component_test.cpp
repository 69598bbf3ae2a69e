// The px4_bridge component on the lockstep executor, a probe playing PX4 (vehicle_status,
// sensor_combined on rt/px4_1/fmu/out/...) and reading what the bridge publishes for the stack:
// rt/mav1/imu in FLU on the container's clock (an invalid sample rejected and counted) and
// rt/mav1/fcu/status (connected while PX4's status arrives, with its mode, then not).
#include "magpie/px4_bridge/px4_bridge_component.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "magpie/px4/px4_defs.hpp"
#include "magpie/runtime/context.hpp"
#include "magpie/runtime/domain.hpp"
#include "magpie/runtime/executor.hpp"
#include "magpie/runtime/msg_convert.hpp"

namespace magpie::px4 {
namespace {

using runtime::CallbackReturn;
using runtime::SToNs;

class Px4Probe : public runtime::Component {
 public:
  bool status = true;
  bool invalid_accel_once = false;
  std::vector<sensor_msgs::msg::Imu> imu;
  std::vector<magpie_msgs::msg::FcuStatus> fcu;

 protected:
  CallbackReturn OnConfigure() override {
    imu_pub_ = CreatePublisher<px4_msgs::msg::SensorCombined>("rt/px4_1/fmu/out/sensor_combined", "sensor");
    status_pub_ = CreatePublisher<px4_msgs::msg::VehicleStatus>("rt/px4_1/fmu/out/vehicle_status", "sensor");
    imu_sub_ = CreateSubscription<sensor_msgs::msg::Imu>("rt/mav1/imu", "sensor",
                                                         [this](const sensor_msgs::msg::Imu& m) { imu.push_back(m); });
    fcu_sub_ = CreateSubscription<magpie_msgs::msg::FcuStatus>(
        "rt/mav1/fcu/status", "latched", [this](const magpie_msgs::msg::FcuStatus& m) { fcu.push_back(m); });
    timer_ = CreateTimer(0.005, [this] { Tick(); });
    return CallbackReturn::kSuccess;
  }

 private:
  void Tick() {
    ++tick_;
    const uint64_t t_us = static_cast<uint64_t>(NowNs() / 1000);
    px4_msgs::msg::SensorCombined s;
    s.timestamp(t_us);
    s.gyro_rad({0.1f, 0.2f, 0.3f});       // FRD
    s.accelerometer_m_s2({0.5f, 1.0f, -9.81f});
    s.accelerometer_timestamp_relative(invalid_accel_once ? kRelativeTimestampInvalid : 0);
    invalid_accel_once = false;
    imu_pub_->Publish(s);
    if (status && tick_ % 40 == 0) {
      px4_msgs::msg::VehicleStatus v;
      v.timestamp(t_us);
      v.arming_state(kArmingStateDisarmed);
      v.nav_state(kNavStatePosctl);
      v.pre_flight_checks_pass(true);
      status_pub_->Publish(v);
    }
  }
  int tick_ = 0;
  std::shared_ptr<runtime::Publisher<px4_msgs::msg::SensorCombined>> imu_pub_;
  std::shared_ptr<runtime::Publisher<px4_msgs::msg::VehicleStatus>> status_pub_;
  std::shared_ptr<runtime::Subscription<sensor_msgs::msg::Imu>> imu_sub_;
  std::shared_ptr<runtime::Subscription<magpie_msgs::msg::FcuStatus>> fcu_sub_;
  std::shared_ptr<runtime::Timer> timer_;
};

TEST(Px4BridgeComponent, RepublishesPx4sImuInFluAndReportsTheLink) {
  runtime::SimClock clock;
  runtime::Executor executor{clock};
  std::string error;
  runtime::ContextOptions options{"mav1", runtime::ReserveLocalDomain(0),
                                  std::string(MAGPIE_SOURCE_DIR) + "/bringup/qos_profiles.xml"};
  auto context = runtime::Context::Create(options, executor, &error);
  ASSERT_TRUE(context) << error;
  Px4BridgeComponent bridge;
  Px4Probe probe;
  runtime::GivenValue ns, timestamps;
  ns.scalar = "px4_1";
  timestamps.scalar = "synced";
  bridge.Bind(*context, "px4_bridge", {{"namespace", ns}, {"px4_timestamps", timestamps}});
  ASSERT_TRUE(bridge.Configure(&error)) << error;
  ASSERT_TRUE(bridge.Activate(&error)) << error;
  probe.Bind(*context, "probe");
  ASSERT_TRUE(probe.Configure(&error)) << error;
  ASSERT_TRUE(probe.Activate(&error)) << error;

  executor.SpinLockstep(clock, SToNs(1.0));
  ASSERT_GE(probe.imu.size(), 190u);
  const sensor_msgs::msg::Imu& m = probe.imu.back();
  EXPECT_EQ(m.header().frame_id(), "mav1/imu");
  EXPECT_EQ(runtime::StampNs(m.header().stamp()), SToNs(1.0)) << "PX4's sample time, synced";
  EXPECT_NEAR(m.angular_velocity().x(), 0.1, 1e-6);
  EXPECT_NEAR(m.angular_velocity().y(), -0.2, 1e-6);
  EXPECT_NEAR(m.angular_velocity().z(), -0.3, 1e-6);
  EXPECT_NEAR(m.linear_acceleration().x(), 0.5, 1e-6);
  EXPECT_NEAR(m.linear_acceleration().y(), -1.0, 1e-6);
  EXPECT_NEAR(m.linear_acceleration().z(), 9.81, 1e-5);
  EXPECT_EQ(m.orientation_covariance()[0], -1.0);
  ASSERT_FALSE(probe.fcu.empty());
  EXPECT_TRUE(probe.fcu.back().connected());
  EXPECT_FALSE(probe.fcu.back().armed());
  EXPECT_TRUE(probe.fcu.back().fcu_preflight_pass());
  EXPECT_EQ(probe.fcu.back().mode(), NavStateName(kNavStatePosctl));

  // An invalid sample: rejected and counted, not published.
  const size_t before = probe.imu.size();
  probe.invalid_accel_once = true;
  executor.SpinLockstep(clock, SToNs(1.0) + SToNs(0.005));
  EXPECT_EQ(bridge.imu_rejected(), 1u);
  EXPECT_EQ(probe.imu.size(), before);
  // PX4's status stops: the link is reported lost after status_timeout_s (1.5 s).
  probe.status = false;
  executor.SpinLockstep(clock, SToNs(3.5));
  EXPECT_FALSE(probe.fcu.back().connected());
  EXPECT_LT(probe.fcu.size(), 12u) << "on change and at 2 Hz, not at the bridge's rate";

  probe.Shutdown();
  bridge.Shutdown();
}

}  // namespace
}  // namespace magpie::px4
