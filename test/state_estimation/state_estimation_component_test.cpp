// The state_estimation component in one process on the lockstep executor: a probe plays the
// drivers (IMU 200 Hz, magnetometer 50 Hz, RTK fix 10 Hz, no VIO) of a MAV standing still at the
// world origin and records rt/<a>/odometry and rt/<a>/estimator/status.
#include "magpie/runtime/domain.hpp"
#include "magpie/state_estimation/state_estimation_component.hpp"

#include <unistd.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "magpie/runtime/context.hpp"
#include "magpie/runtime/executor.hpp"
#include "magpie/runtime/msg_convert.hpp"
#include "magpie_msgs/msg/agent_state.hpp"

namespace magpie::estimation {
namespace {

using runtime::CallbackReturn;
using runtime::SToNs;
namespace health = magpie_msgs::msg::AgentState_Constants;

// A DDS domain no other concurrently running test process holds (magpie/runtime/domain.hpp).
int UniqueDomain() { return runtime::ReserveLocalDomain(3); }
std::string QosFile() { return std::string(MAGPIE_SOURCE_DIR) + "/bringup/qos_profiles.xml"; }

class Drivers : public runtime::Component {
 public:
  std::vector<magpie_msgs::msg::EstimatorStatus> statuses;
  std::vector<int64_t> status_receive_ns;
  size_t odometry = 0;
  int64_t first_odometry_ns = -1;
  int64_t nan_imu_at_ns = -1;  // publish one NaN IMU sample at this time

 protected:
  CallbackReturn OnConfigure() override {
    imu_ = CreatePublisher<sensor_msgs::msg::Imu>(AgentTopic("imu"), "sensor");
    mag_ = CreatePublisher<sensor_msgs::msg::MagneticField>(AgentTopic("magnetic_field"), "sensor");
    gnss_ = CreatePublisher<sensor_msgs::msg::NavSatFix>(AgentTopic("gnss/fix"), "sensor");
    odometry_sub_ = CreateSubscription<nav_msgs::msg::Odometry>(
        AgentTopic("odometry"), "sensor", [this](const nav_msgs::msg::Odometry&) {
          if (odometry++ == 0) first_odometry_ns = NowNs();
        });
    status_sub_ = CreateSubscription<magpie_msgs::msg::EstimatorStatus>(
        AgentTopic("estimator/status"), "latched", [this](const magpie_msgs::msg::EstimatorStatus& m) {
          statuses.push_back(m);
          status_receive_ns.push_back(NowNs());
        });
    timer_ = CreateTimer(0.005, [this] { Tick(); });
    return CallbackReturn::kSuccess;
  }

 private:
  void Tick() {
    const int64_t now = NowNs();
    sensor_msgs::msg::Imu imu;
    runtime::SetStampNs(imu.header().stamp(), now);
    imu.header().frame_id(agent_id() + "/imu");
    imu.linear_acceleration().z(9.80665);
    if (now == nan_imu_at_ns) imu.linear_acceleration().x(std::numeric_limits<double>::quiet_NaN());
    imu_->Publish(imu);
    if (tick_ % 4 == 0) {
      sensor_msgs::msg::MagneticField m;
      runtime::SetStampNs(m.header().stamp(), now);
      m.magnetic_field().x(2.0e-5);  // body x towards magnetic north: yaw 90 deg in ENU
      m.magnetic_field().z(-4.0e-5);
      mag_->Publish(m);
    }
    if (tick_ % 20 == 0 && now >= SToNs(1.0)) {
      using sensor_msgs::msg::NavSatStatus_Constants::STATUS_GBAS_FIX;
      sensor_msgs::msg::NavSatFix f;
      runtime::SetStampNs(f.header().stamp(), now);
      f.status().status(STATUS_GBAS_FIX);
      f.latitude(24.4175);
      f.longitude(54.4390);
      f.altitude(0.15);  // the antenna, 15 cm above the body origin on the ground
      f.position_covariance({4e-4, 0, 0, 0, 4e-4, 0, 0, 0, 1.6e-3});
      f.position_covariance_type(sensor_msgs::msg::NavSatFix_Constants::COVARIANCE_TYPE_DIAGONAL_KNOWN);
      gnss_->Publish(f);
    }
    ++tick_;
  }

  int64_t tick_ = 0;
  std::shared_ptr<runtime::Publisher<sensor_msgs::msg::Imu>> imu_;
  std::shared_ptr<runtime::Publisher<sensor_msgs::msg::MagneticField>> mag_;
  std::shared_ptr<runtime::Publisher<sensor_msgs::msg::NavSatFix>> gnss_;
  std::shared_ptr<runtime::Subscription<nav_msgs::msg::Odometry>> odometry_sub_;
  std::shared_ptr<runtime::Subscription<magpie_msgs::msg::EstimatorStatus>> status_sub_;
  std::shared_ptr<runtime::Timer> timer_;
};

TEST(StateEstimationComponent, StatusReportsHealthBeforeAndAfterInitialisationAndCountsRejections) {
  runtime::SimClock clock;
  runtime::Executor executor(clock);
  std::string error;
  // The sensors stand for publishers elsewhere: through DDS, where the receive-side check runs.
  runtime::ContextOptions options{"mav1", UniqueDomain(), QosFile()};
  options.intra_process = false;
  auto context = runtime::Context::Create(options, executor, &error);
  ASSERT_TRUE(context) << error;
  StateEstimationComponent estimator;
  Drivers drivers;
  drivers.nan_imu_at_ns = SToNs(4.0);
  estimator.Bind(*context, "state_estimation");
  ASSERT_TRUE(estimator.Configure(&error)) << error;
  ASSERT_TRUE(estimator.Activate(&error)) << error;
  drivers.Bind(*context, "drivers");
  ASSERT_TRUE(drivers.Configure(&error)) << error;
  ASSERT_TRUE(drivers.Activate(&error)) << error;
  executor.SpinLockstep(clock, SToNs(6.0));

  ASSERT_GE(drivers.statuses.size(), 3u);
  // Before the first fix: a status (not initialised), no odometry.
  const auto& first = drivers.statuses.front();
  EXPECT_EQ(first.agent_id(), "mav1");
  EXPECT_EQ(first.health(), health::HEALTH_NOT_INITIALISED);
  EXPECT_EQ(first.health_name(), "not_initialised");
  EXPECT_FALSE(first.odometry_published());
  EXPECT_LT(drivers.status_receive_ns.front(), SToNs(0.1));
  ASSERT_GT(drivers.odometry, 0u);
  EXPECT_GE(drivers.first_odometry_ns, SToNs(1.0));

  // After: GNSS in use, no VIO -> vio_lost, odometry published, sigma from the covariance.
  const auto& last = drivers.statuses.back();
  EXPECT_EQ(last.health(), static_cast<uint8_t>(estimator.estimator()->health()));
  EXPECT_EQ(last.health(), health::HEALTH_VIO_LOST);
  EXPECT_TRUE(last.odometry_published());
  EXPECT_GT(last.position_stddev(), 0.0);
  EXPECT_LT(last.position_stddev(), 0.1);
  EXPECT_GT(last.yaw_stddev(), 0.0);
  EXPECT_EQ(last.health_changes(), 1u);
  // The NaN IMU sample is rejected on receipt by the runtime's check and counted there, never
  // propagated (the estimator's own non-finite rejection is its unit test).
  EXPECT_EQ(last.imu_rejected(), 0u);
  EXPECT_EQ(estimator.estimator()->counters().Rejected(Input::kImu, RejectReason::kNonFinite), 0u);
  ASSERT_EQ(context->rejected().count("rt/mav1/imu"), 1u);
  EXPECT_EQ(context->rejected().at("rt/mav1/imu").malformed, 1u);
  EXPECT_EQ(context->rejected().at("rt/mav1/imu").last_reason, "field linear_acceleration.x is nan");
  EXPECT_GT(last.gnss_accepted(), 30u);
  EXPECT_GT(last.imu_accepted(), 1000u);
  EXPECT_EQ(last.vio_accepted(), 0u);

  // One status per second of estimator time plus one per health change, stamped with IMU time.
  EXPECT_GE(drivers.statuses.size(), 6u);
  EXPECT_LE(drivers.statuses.size(), 8u);
  for (size_t i = 1; i < drivers.statuses.size(); ++i) {
    EXPECT_GE(runtime::StampNs(drivers.statuses[i].header().stamp()),
              runtime::StampNs(drivers.statuses[i - 1].header().stamp()));
  }
  estimator.Shutdown();
  drivers.Shutdown();
}

}  // namespace
}  // namespace magpie::estimation
