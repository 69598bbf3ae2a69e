#include "magpie/px4/sensors.hpp"

#include <cmath>

#include "magpie/px4/frames.hpp"

namespace magpie::px4 {

Px4Clock::Px4Clock(Mode mode, double window_s)
    : mode_(mode), window_ns_(static_cast<int64_t>(std::llround(window_s * 1e9))) {}

void Px4Clock::Observe(int64_t local_ns, uint64_t px4_us) {
  if (mode_ == Mode::kSynced) return;
  const int64_t offset = local_ns - static_cast<int64_t>(px4_us) * 1000;
  // A monotonic deque: the front is the window's minimum.
  while (!window_.empty() && window_.back().second >= offset) window_.pop_back();
  window_.emplace_back(local_ns, offset);
  while (window_.front().first < local_ns - window_ns_) window_.pop_front();
}

std::optional<int64_t> Px4Clock::ToLocal(uint64_t px4_us) const {
  const int64_t t = static_cast<int64_t>(px4_us) * 1000;
  if (mode_ == Mode::kSynced) return t;
  if (window_.empty()) return std::nullopt;
  return t + window_.front().second;
}

std::optional<ImuSample> MapSensorCombined(const SensorCombinedInput& in, int64_t local_ns, const Px4Clock& clock,
                                           std::string* reason) {
  auto reject = [&](const char* why) -> std::optional<ImuSample> {
    if (reason) *reason = why;
    return std::nullopt;
  };
  if (in.accelerometer_timestamp_relative_us == kRelativeTimestampInvalid) return reject("accelerometer flagged invalid");
  const Eigen::Vector3d gyro(in.gyro_rad[0], in.gyro_rad[1], in.gyro_rad[2]);
  const Eigen::Vector3d accel(in.accelerometer_m_s2[0], in.accelerometer_m_s2[1], in.accelerometer_m_s2[2]);
  if (!gyro.allFinite() || !accel.allFinite()) return reject("a value is not finite");
  if (gyro.cwiseAbs().maxCoeff() > 35.0 || accel.cwiseAbs().maxCoeff() > 160.0) return reject("a value beyond the sensor's range");
  const std::optional<int64_t> t = clock.ToLocal(in.timestamp_us);
  if (!t) return reject("PX4's clock not known yet");
  if (std::llabs(*t - local_ns) > 500'000'000LL) return reject("its time is more than 0.5 s from the arrival");
  ImuSample s;
  s.stamp_ns = *t;
  s.gyro_B_radps = FrdToFlu(gyro);
  s.accel_B_mps2 = FrdToFlu(accel);
  s.clipping = in.accelerometer_clipping != 0 || in.gyro_clipping != 0;
  return s;
}

}  // namespace magpie::px4
