// Pre-flight checks (docs/hardware.md "Pre-flight checks"): what must hold before a MAV may take
// off, evaluated from what its container receives: every sensor alive at its rate, the state
// estimate healthy, the GNSS fix good enough, the flight controller linked and ready, the gripper
// MCU answering. A plain class on an injected clock (nanoseconds of the container's clock); the
// preflight component feeds it and publishes its report, the mission refuses to take off while the
// report is not ok. No DDS.
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <string>
#include <vector>

namespace magpie::preflight {

// The inputs with a rate check. Names are the report's (and the parameters': min_<name>_hz).
enum class Stream : uint8_t { kImu, kMagnetometer, kGnss, kVio, kCamera, kGripper, kBattery };
inline constexpr int kStreams = 7;
const char* StreamName(Stream s);

struct PreflightOptions {
  // Each stream must deliver at least this many samples per second over the last window_s
  // [Hz]; 0 disables its check.
  double min_rate_hz[kStreams] = {100.0, 20.0, 2.5, 10.0, 4.0, 20.0, 2.0};
  double window_s = 1.0;                // (0, 10] s
  bool require_estimator_nominal = true;
  double estimator_timeout_s = 3.0;     // its status older than this: not known, (0, 60] s
  // The newest GNSS fix: NavSatStatus.status at least min_gnss_status (-1 none, 0 fix, 1 SBAS,
  // 2 GBAS: RTK) and its horizontal 1-sigma at most max_gnss_sigma_m (RTK fixed ~0.02 m, float
  // ~0.3 m: the status alone does not tell them apart); max_gnss_sigma_m <= 0 disables that part.
  int min_gnss_status = 2;
  double max_gnss_sigma_m = 0.1;
  bool require_fcu = false;             // the FCU's status must be fresh, connected, not in failsafe
  bool require_fcu_preflight = true;    // ... and its own pre-flight checks pass (with require_fcu)
  double fcu_timeout_s = 2.0;           // (0, 60] s
  std::string Validate() const;         // empty when valid, else the field and its range
};

struct EstimatorInput {
  bool nominal = false;
  std::string health;  // "nominal", "gnss_lost", ...
};
struct GnssInput {
  int status = -1;           // NavSatStatus.status
  double sigma_h_m = -1.0;   // sqrt of the larger horizontal covariance diagonal; < 0 unknown
};
struct FcuInput {
  bool connected = false, failsafe = false, fcu_preflight_pass = false;
  std::string mode;
};

struct PreflightReport {
  bool ok = false;
  int checks = 0;                     // enabled checks evaluated
  std::vector<std::string> failures;  // "imu: 12.0 Hz over the last 1.0 s, needs >= 100 Hz"
};

class PreflightChecker {
 public:
  explicit PreflightChecker(const PreflightOptions& options);

  // A sample of `s` received at now_ns (the container's clock, non-decreasing).
  void OnSample(Stream s, int64_t now_ns);
  void OnEstimator(int64_t now_ns, const EstimatorInput& e);
  void OnGnss(int64_t now_ns, const GnssInput& g);  // also counts as a kGnss sample
  void OnFcu(int64_t now_ns, const FcuInput& f);

  PreflightReport Evaluate(int64_t now_ns);
  const PreflightOptions& options() const { return options_; }

 private:
  PreflightOptions options_;
  int64_t first_ns_ = -1;  // the first input of any kind: windows are judged once full
  std::deque<int64_t> samples_[kStreams];
  int64_t estimator_ns_ = -1, gnss_ns_ = -1, fcu_ns_ = -1;
  EstimatorInput estimator_;
  GnssInput gnss_;
  FcuInput fcu_;
};

}  // namespace magpie::preflight
