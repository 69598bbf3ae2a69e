// idl/px4_msgs: ROS 2 type names, the constants agree with magpie/px4/px4_defs.hpp, and the CDR
// layout of fixed-size messages is PX4's (field sizes and alignment in order).
#include <gtest/gtest.h>

#include <fastdds/rtps/common/SerializedPayload.h>

#include "magpie/px4/px4_defs.hpp"
#include "magpie/px4/sensors.hpp"
#include "px4_msgs/msg/offboard_control_mode.hpp"
#include "px4_msgs/msg/vehicle_attitude_setpoint.hpp"
#include "px4_msgs/msg/vehicle_command.hpp"
#include "px4_msgs/msg/vehicle_command_ack.hpp"
#include "px4_msgs/msg/vehicle_odometry.hpp"
#include "px4_msgs/msg/sensor_combined.hpp"
#include "px4_msgs/msg/vehicle_status.hpp"

namespace magpie::px4 {
namespace {

template <class T>
uint32_t SerializedLength(T& msg) {
  typename magpie::msgs::PubSubTypeOf<T>::type type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.m_typeSize);
  EXPECT_TRUE(type.serialize(&msg, &payload));
  return payload.length - 4;  // without the encapsulation header
}

TEST(Px4Idl, TypeNamesAreRos2s) {
  EXPECT_STREQ(px4_msgs::msg::VehicleStatusPubSubType().getName(), "px4_msgs::msg::dds_::VehicleStatus_");
  EXPECT_STREQ(px4_msgs::msg::OffboardControlModePubSubType().getName(), "px4_msgs::msg::dds_::OffboardControlMode_");
  EXPECT_STREQ(px4_msgs::msg::VehicleAttitudeSetpointPubSubType().getName(),
               "px4_msgs::msg::dds_::VehicleAttitudeSetpoint_");
}

TEST(Px4Idl, ConstantsAgreeWithThePureDefinitions) {
  namespace vc = px4_msgs::msg::VehicleCommand_Constants;
  namespace ack = px4_msgs::msg::VehicleCommandAck_Constants;
  namespace vs = px4_msgs::msg::VehicleStatus_Constants;
  namespace od = px4_msgs::msg::VehicleOdometry_Constants;
  EXPECT_EQ(vc::VEHICLE_CMD_DO_SET_MODE, kCmdDoSetMode);
  EXPECT_EQ(vc::VEHICLE_CMD_COMPONENT_ARM_DISARM, kCmdComponentArmDisarm);
  EXPECT_EQ(vc::VEHICLE_CMD_NAV_LAND, kCmdNavLand);
  EXPECT_EQ(ack::VEHICLE_CMD_RESULT_ACCEPTED, kResultAccepted);
  EXPECT_EQ(ack::VEHICLE_CMD_RESULT_TEMPORARILY_REJECTED, kResultTemporarilyRejected);
  EXPECT_EQ(ack::VEHICLE_CMD_RESULT_DENIED, kResultDenied);
  EXPECT_EQ(ack::VEHICLE_CMD_RESULT_UNSUPPORTED, kResultUnsupported);
  EXPECT_EQ(ack::VEHICLE_CMD_RESULT_IN_PROGRESS, kResultInProgress);
  EXPECT_EQ(vs::ARMING_STATE_DISARMED, kArmingStateDisarmed);
  EXPECT_EQ(vs::ARMING_STATE_ARMED, kArmingStateArmed);
  EXPECT_EQ(vs::NAVIGATION_STATE_OFFBOARD, kNavStateOffboard);
  EXPECT_EQ(vs::NAVIGATION_STATE_AUTO_LOITER, kNavStateAutoLoiter);
  EXPECT_EQ(vs::NAVIGATION_STATE_AUTO_LAND, kNavStateAutoLand);
  EXPECT_EQ(vs::ARM_DISARM_REASON_AUTO_DISARM_LAND, kArmDisarmReasonAutoDisarmLand);
  EXPECT_EQ(od::POSE_FRAME_NED, kPoseFrameNed);
  EXPECT_EQ(px4_msgs::msg::SensorCombined_Constants::RELATIVE_TIMESTAMP_INVALID, kRelativeTimestampInvalid);
}

// CDR (XCDR1, as ROS 2's rmw_fastrtps): each primitive aligned to its size from the start of
// the payload. Expected lengths computed by hand from PX4's field order.
TEST(Px4Idl, SerialisedLengthsArePx4Layouts) {
  px4_msgs::msg::OffboardControlMode mode;
  EXPECT_EQ(SerializedLength(mode), 8u + 7u);  // u64 + 7 bool
  px4_msgs::msg::VehicleAttitudeSetpoint sp;
  EXPECT_EQ(SerializedLength(sp), 8u + 4 * 4 + 4 * 4 + 3 * 4 + 2);  // u64, 4 f32, f32[4], f32[3], 2 bool
  px4_msgs::msg::VehicleCommandAck a;
  // u64 | u32 command | u8 result, u8 param1, (2 pad) i32 | u8 target_system, (1 pad) u16 | bool
  EXPECT_EQ(SerializedLength(a), 8u + 4 + 1 + 1 + 2 + 4 + 1 + 1 + 2 + 1);
  px4_msgs::msg::VehicleCommand c;
  // u64 | 4 f32 | (0 pad) 2 f64 | f32 | u32 | 3 u8, (1 pad) u16 | u8, bool
  EXPECT_EQ(SerializedLength(c), 8u + 16 + 16 + 4 + 4 + 3 + 1 + 2 + 1 + 1);
  px4_msgs::msg::VehicleStatus st;
  // 3 u64 (24) | 3 u8 (27) pad to 32 | u64 (40) | 3 u8 (43) pad 44 | 2 u32 (52) | u16 (54) |
  // 2 u8 (56) | 26 one-byte fields from failsafe to pre_flight_checks_pass (82)
  EXPECT_EQ(SerializedLength(st), 82u);
  px4_msgs::msg::SensorCombined imu;
  // u64 | f32[3] (20) | u32 (24) | i32 (28) | f32[3] (40) | u32 (44) | 4 u8 (48)
  EXPECT_EQ(SerializedLength(imu), 48u);
}

}  // namespace
}  // namespace magpie::px4
