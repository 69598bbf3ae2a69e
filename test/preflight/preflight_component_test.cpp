// The preflight component on the lockstep executor: a probe plays the drivers, the estimator
// and px4_bridge at the simulator's rates; the status is ok once a window of inputs has
// arrived, names a sensor that stops, a fix that degrades and a lost FCU link, and recovers.
#include "magpie/preflight/preflight_component.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "magpie/runtime/context.hpp"
#include "magpie/runtime/domain.hpp"
#include "magpie/runtime/executor.hpp"

namespace magpie::preflight {
namespace {

using runtime::CallbackReturn;
using runtime::SToNs;

class Probe : public runtime::Component {
 public:
  bool imu = true, fcu_connected = true;
  double gnss_sigma_m = 0.02;
  std::vector<magpie_msgs::msg::PreflightStatus> statuses;

 protected:
  CallbackReturn OnConfigure() override {
    imu_ = CreatePublisher<sensor_msgs::msg::Imu>(AgentTopic("imu"), "sensor");
    mag_ = CreatePublisher<sensor_msgs::msg::MagneticField>(AgentTopic("magnetic_field"), "sensor");
    vio_ = CreatePublisher<nav_msgs::msg::Odometry>(AgentTopic("vio/odometry"), "sensor");
    image_ = CreatePublisher<sensor_msgs::msg::Image>(AgentTopic("camera/image_raw"), "sensor");
    gripper_ = CreatePublisher<magpie_msgs::msg::GripperState>(AgentTopic("gripper/raw"), "sensor");
    battery_ = CreatePublisher<sensor_msgs::msg::BatteryState>(AgentTopic("battery"), "sensor");
    gnss_ = CreatePublisher<sensor_msgs::msg::NavSatFix>(AgentTopic("gnss/fix"), "sensor");
    estimator_ = CreatePublisher<magpie_msgs::msg::EstimatorStatus>(AgentTopic("estimator/status"), "latched");
    fcu_ = CreatePublisher<magpie_msgs::msg::FcuStatus>(AgentTopic("fcu/status"), "latched");
    status_sub_ = CreateSubscription<magpie_msgs::msg::PreflightStatus>(
        AgentTopic("preflight/status"), "latched",
        [this](const magpie_msgs::msg::PreflightStatus& m) { statuses.push_back(m); });
    timer_ = CreateTimer(0.005, [this] { Tick(); });
    return CallbackReturn::kSuccess;
  }

 private:
  void Tick() {
    ++tick_;
    if (imu) imu_->Publish(sensor_msgs::msg::Imu());
    if (tick_ % 4 == 0) mag_->Publish(sensor_msgs::msg::MagneticField());
    if (tick_ % 4 == 0) gripper_->Publish(magpie_msgs::msg::GripperState());
    if (tick_ % 10 == 0) vio_->Publish(nav_msgs::msg::Odometry());
    if (tick_ % 20 == 0) {
      sensor_msgs::msg::Image m;
      m.width(4);
      m.height(2);
      m.step(4);
      m.encoding("mono8");
      m.data().assign(8, 0);
      image_->Publish(m);
      battery_->Publish(sensor_msgs::msg::BatteryState());
      sensor_msgs::msg::NavSatFix f;
      f.status().status(2);
      f.position_covariance({gnss_sigma_m * gnss_sigma_m, 0, 0, 0, gnss_sigma_m * gnss_sigma_m, 0, 0, 0, 0.0016});
      f.position_covariance_type(2);
      gnss_->Publish(f);
    }
    if (tick_ % 200 == 0) {
      magpie_msgs::msg::EstimatorStatus e;
      e.health(1);
      e.health_name("nominal");
      estimator_->Publish(e);
      magpie_msgs::msg::FcuStatus s;
      s.connected(fcu_connected);
      s.fcu_preflight_pass(fcu_connected);
      s.mode(fcu_connected ? "OFFBOARD" : "");
      fcu_->Publish(s);
    }
  }
  int tick_ = 0;
  std::shared_ptr<runtime::Publisher<sensor_msgs::msg::Imu>> imu_;
  std::shared_ptr<runtime::Publisher<sensor_msgs::msg::MagneticField>> mag_;
  std::shared_ptr<runtime::Publisher<nav_msgs::msg::Odometry>> vio_;
  std::shared_ptr<runtime::Publisher<sensor_msgs::msg::Image>> image_;
  std::shared_ptr<runtime::Publisher<magpie_msgs::msg::GripperState>> gripper_;
  std::shared_ptr<runtime::Publisher<sensor_msgs::msg::BatteryState>> battery_;
  std::shared_ptr<runtime::Publisher<sensor_msgs::msg::NavSatFix>> gnss_;
  std::shared_ptr<runtime::Publisher<magpie_msgs::msg::EstimatorStatus>> estimator_;
  std::shared_ptr<runtime::Publisher<magpie_msgs::msg::FcuStatus>> fcu_;
  std::shared_ptr<runtime::Subscription<magpie_msgs::msg::PreflightStatus>> status_sub_;
  std::shared_ptr<runtime::Timer> timer_;
};

class PreflightComponentTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string error;
    runtime::ContextOptions options{"mav1", runtime::ReserveLocalDomain(0),
                                    std::string(MAGPIE_SOURCE_DIR) + "/bringup/qos_profiles.xml"};
    context_ = runtime::Context::Create(options, executor_, &error);
    ASSERT_TRUE(context_) << error;
  }
  void TearDown() override {
    probe_.Shutdown();
    preflight_.Shutdown();
  }
  void Start(bool require_fcu) {
    std::string error;
    runtime::GivenValue v;
    v.scalar = require_fcu ? "true" : "false";
    preflight_.Bind(*context_, "preflight", {{"require_fcu", v}});
    ASSERT_TRUE(preflight_.Configure(&error)) << error;
    ASSERT_TRUE(preflight_.Activate(&error)) << error;
    probe_.Bind(*context_, "probe");
    ASSERT_TRUE(probe_.Configure(&error)) << error;
    ASSERT_TRUE(probe_.Activate(&error)) << error;
  }
  std::string Failures() const {
    std::string s;
    for (const auto& f : probe_.statuses.back().failures()) s += f + "\n";
    return s;
  }

  runtime::SimClock clock_;
  runtime::Executor executor_{clock_};
  std::unique_ptr<runtime::Context> context_;
  PreflightComponent preflight_;
  Probe probe_;
};

TEST_F(PreflightComponentTest, PassesOnceInputsArriveAndNamesEachLossUntilItRecovers) {
  Start(/*require_fcu=*/true);
  executor_.SpinLockstep(clock_, SToNs(0.5));
  ASSERT_FALSE(probe_.statuses.empty());
  EXPECT_FALSE(probe_.statuses.back().ok()) << "not judged before a window of inputs";
  executor_.SpinLockstep(clock_, SToNs(2.5));
  ASSERT_TRUE(probe_.statuses.back().ok()) << Failures();
  EXPECT_EQ(probe_.statuses.back().checks(), 10u);
  // The IMU stops: named within a window.
  probe_.imu = false;
  executor_.SpinLockstep(clock_, SToNs(4.0));
  ASSERT_FALSE(probe_.statuses.back().ok());
  EXPECT_EQ(Failures(), "imu: nothing for 1.0 s, needs >= 100 Hz\n");
  probe_.imu = true;
  executor_.SpinLockstep(clock_, SToNs(5.5));
  EXPECT_TRUE(probe_.statuses.back().ok()) << Failures();
  // RTK drops to float accuracy, then the FCU link goes.
  probe_.gnss_sigma_m = 0.3;
  executor_.SpinLockstep(clock_, SToNs(6.5));
  EXPECT_EQ(Failures(), "gnss fix: 0.300 m horizontal 1-sigma, needs <= 0.100 m (RTK fixed)\n");
  probe_.gnss_sigma_m = 0.02;
  probe_.fcu_connected = false;
  executor_.SpinLockstep(clock_, SToNs(8.0));
  EXPECT_EQ(Failures(), "fcu: not connected (its own status does not arrive)\n");
  // Published on each change and once a second: a few dozen samples over 8 s, not one per tick.
  EXPECT_LT(probe_.statuses.size(), 30u);
  EXPECT_GE(probe_.statuses.size(), 8u);
}

TEST_F(PreflightComponentTest, BadParametersFailConfigureNamingThem) {
  std::string error;
  runtime::GivenValue v;
  v.scalar = "-3";
  v.origin = "test.yaml:7: components.preflight.parameters.min_imu_hz";
  preflight_.Bind(*context_, "preflight", {{"min_imu_hz", v}});
  EXPECT_FALSE(preflight_.Configure(&error));
  EXPECT_NE(error.find("test.yaml:7: components.preflight.parameters.min_imu_hz: expected a number in [0, 10000] Hz, got -3"),
            std::string::npos)
      << error;
}

}  // namespace
}  // namespace magpie::preflight
