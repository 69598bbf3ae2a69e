// The PX4 v1.15 values magpie uses (px4_msgs 1.15.4, msg/*.msg; MAVLink common.xml for the
// mode flag and PX4's custom main modes, src/modules/commander/px4_custom_mode.h), as plain
// constants so the pure libraries need no generated type. The IDL in idl/px4_msgs/ carries the
// same numbers; test/px4 checks they agree.
#pragma once

#include <cstdint>

namespace magpie::px4 {

// VehicleCommand.command
inline constexpr uint32_t kCmdNavLand = 21;
inline constexpr uint32_t kCmdDoSetMode = 176;           // param1 MAV_MODE flags, param2 main, param3 sub
inline constexpr uint32_t kCmdComponentArmDisarm = 400;  // param1 1 arm / 0 disarm, param2 21196 force
inline constexpr float kArmForceMagic = 21196.0f;        // param2 of ARM_DISARM: force (skip checks)
// DO_SET_MODE: MAV_MODE_FLAG_CUSTOM_MODE_ENABLED in param1, PX4's main mode in param2.
inline constexpr float kMavModeFlagCustomModeEnabled = 1.0f;
inline constexpr float kPx4MainModePosctl = 3.0f;
inline constexpr float kPx4MainModeAuto = 4.0f;
inline constexpr float kPx4MainModeOffboard = 6.0f;
inline constexpr float kPx4AutoSubModeLoiter = 3.0f;
inline constexpr float kPx4AutoSubModeLand = 6.0f;

// VehicleCommandAck.result (MAV_RESULT)
inline constexpr uint8_t kResultAccepted = 0;
inline constexpr uint8_t kResultTemporarilyRejected = 1;
inline constexpr uint8_t kResultDenied = 2;
inline constexpr uint8_t kResultUnsupported = 3;
inline constexpr uint8_t kResultFailed = 4;
inline constexpr uint8_t kResultInProgress = 5;
inline constexpr uint8_t kResultCancelled = 6;
const char* ResultName(uint8_t result);

// VehicleStatus
inline constexpr uint8_t kArmingStateDisarmed = 1;
inline constexpr uint8_t kArmingStateArmed = 2;
inline constexpr uint8_t kNavStateManual = 0;
inline constexpr uint8_t kNavStatePosctl = 2;
inline constexpr uint8_t kNavStateAutoLoiter = 4;  // "Hold"
inline constexpr uint8_t kNavStateAutoRtl = 5;
inline constexpr uint8_t kNavStateDescend = 12;
inline constexpr uint8_t kNavStateTermination = 13;
inline constexpr uint8_t kNavStateOffboard = 14;
inline constexpr uint8_t kNavStateAutoLand = 18;
const char* NavStateName(uint8_t nav_state);
inline constexpr uint8_t kArmDisarmReasonCommandExternal = 4;
inline constexpr uint8_t kArmDisarmReasonAutoDisarmLand = 7;
inline constexpr uint8_t kVehicleTypeRotaryWing = 1;
inline constexpr uint8_t kMavTypeHexarotor = 13;  // MAV_TYPE, VehicleStatus.system_type

// VehicleOdometry frames
inline constexpr uint8_t kPoseFrameNed = 1;
inline constexpr uint8_t kVelocityFrameNed = 1;

}  // namespace magpie::px4

#include <string>

namespace magpie::px4 {

// A topic as PX4 v1.15's uXRCE-DDS client names it (src/modules/uxrce_dds_client, utilities.hpp
// generate_topic_name): "rt/fmu/<direction>/<name>", or "rt/<ns>/fmu/<direction>/<name>" with a
// client namespace (multi-vehicle SITL: "px4_1", "px4_2", ...). direction: "in" (to PX4) or
// "out" (from PX4). v1.15 has no message-version suffixes (v1.16 added "_v1" to some names).
inline std::string Px4Topic(const std::string& ns, const std::string& direction,
                            const std::string& name) {
  return "rt/" + (ns.empty() ? std::string() : ns + "/") + "fmu/" + direction + "/" + name;
}

}  // namespace magpie::px4
