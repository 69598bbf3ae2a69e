#include "magpie/state_estimation/types.hpp"

#include <sstream>

namespace magpie::estimation {

const char* ToString(Health health) {
  switch (health) {
    case Health::kNotInitialised:
      return "not_initialised";
    case Health::kNominal:
      return "nominal";
    case Health::kGnssLost:
      return "gnss_lost";
    case Health::kVioLost:
      return "vio_lost";
    case Health::kDegraded:
      return "degraded";
  }
  return "unknown";
}

const char* ToString(Input input) {
  switch (input) {
    case Input::kImu:
      return "imu";
    case Input::kVio:
      return "vio";
    case Input::kGnss:
      return "gnss";
    case Input::kMag:
      return "mag";
  }
  return "unknown";
}

const char* ToString(RejectReason reason) {
  switch (reason) {
    case RejectReason::kNonFinite:
      return "non_finite";
    case RejectReason::kOutOfRange:
      return "out_of_range";
    case RejectReason::kBadQuaternion:
      return "bad_quaternion";
    case RejectReason::kBadCovariance:
      return "bad_covariance";
    case RejectReason::kTimeBackwards:
      return "time_backwards";
    case RejectReason::kTooOld:
      return "too_old";
    case RejectReason::kTooFarInFuture:
      return "too_far_in_future";
    case RejectReason::kGated:
      return "gated";
    case RejectReason::kNoFix:
      return "no_fix";
    case RejectReason::kVioUnhealthy:
      return "vio_unhealthy";
    case RejectReason::kInitFailed:
      return "init_failed";
  }
  return "unknown";
}

uint64_t Counters::TotalRejected(Input input) const {
  uint64_t total = 0;
  for (uint64_t n : rejected[static_cast<int>(input)]) total += n;
  return total;
}

std::string Counters::ToString() const {
  std::ostringstream out;
  for (int i = 0; i < kNumInputs; ++i) {
    const char* name = estimation::ToString(static_cast<Input>(i));
    out << name << ".accepted=" << accepted[i] << "\n";
    if (ignored_before_init[i] > 0) {
      out << name << ".ignored_before_init=" << ignored_before_init[i] << "\n";
    }
    for (int r = 0; r < kNumRejectReasons; ++r) {
      if (rejected[i][r] == 0) continue;
      out << name << ".rejected." << estimation::ToString(static_cast<RejectReason>(r)) << "="
          << rejected[i][r] << "\n";
    }
  }
  out << "gnss_recoveries=" << gnss_recoveries << "\ngnss_drift_recoveries=" << gnss_drift_recoveries
      << "\nvio_failures=" << vio_failures
      << "\nvio_timeouts=" << vio_timeouts << "\nvio_reanchors=" << vio_reanchors
      << "\nimu_gaps=" << imu_gaps << "\nrestarts=" << restarts
      << "\nrepropagations=" << repropagations << "\n";
  return out.str();
}

}  // namespace magpie::estimation
