// PX4's sensors in magpie's frames and clock (docs/hardware.md "PX4 (uXRCE-DDS)"): the IMU of
// SensorCombined (FRD) as magpie's body-frame (FLU) sample, stamped on the container's clock.
// Pure: no DDS.
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>

#include <Eigen/Core>

namespace magpie::px4 {

inline constexpr int32_t kRelativeTimestampInvalid = 2147483647;  // SensorCombined: that sensor invalid

// PX4 timestamps (us since PX4's boot) -> the container's clock [ns]. kSynced: they already are
// the container's time base (the simulator; PX4 with UXRCE_DDS_SYNCT on the same time base).
// kEstimate: the offset is the smallest (arrival - PX4 timestamp) over the last window_s, the
// usual estimate without a time-sync protocol: it errs late by the smallest transport delay.
class Px4Clock {
 public:
  enum class Mode { kSynced, kEstimate };
  explicit Px4Clock(Mode mode = Mode::kEstimate, double window_s = 2.0);
  // A message stamped px4_us arrived at local_ns.
  void Observe(int64_t local_ns, uint64_t px4_us);
  // px4_us on the container's clock; nothing before the first Observe in kEstimate.
  std::optional<int64_t> ToLocal(uint64_t px4_us) const;
  Mode mode() const { return mode_; }

 private:
  Mode mode_;
  int64_t window_ns_;
  std::deque<std::pair<int64_t, int64_t>> window_;  // (local_ns, offset_ns), offsets increasing
};

struct SensorCombinedInput {
  uint64_t timestamp_us = 0;
  std::array<float, 3> gyro_rad{};            // FRD
  uint32_t gyro_integral_dt_us = 0;
  int32_t accelerometer_timestamp_relative_us = 0;
  std::array<float, 3> accelerometer_m_s2{};  // FRD
  uint32_t accelerometer_integral_dt_us = 0;
  uint8_t accelerometer_clipping = 0, gyro_clipping = 0;
};

struct ImuSample {
  int64_t stamp_ns = 0;                       // the gyro's sample time on the container's clock
  Eigen::Vector3d gyro_B_radps = Eigen::Vector3d::Zero();   // FLU
  Eigen::Vector3d accel_B_mps2 = Eigen::Vector3d::Zero();   // FLU, specific force
  bool clipping = false;                      // PX4 reported clipping on an axis
};

// Maps a SensorCombined received at local_ns. Nothing, with *reason, when the accelerometer is
// flagged invalid, a value is not finite or beyond the sensors' range (gyro 35 rad/s, accel
// 160 m/s^2), the clock is not known yet, or the sample's time is more than 0.5 s from local_ns.
std::optional<ImuSample> MapSensorCombined(const SensorCombinedInput& in, int64_t local_ns, const Px4Clock& clock,
                                           std::string* reason);

}  // namespace magpie::px4
