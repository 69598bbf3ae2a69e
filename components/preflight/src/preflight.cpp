#include "magpie/preflight/preflight.hpp"

#include <cmath>
#include <cstdio>

namespace magpie::preflight {
namespace {

std::string Fmt(const char* format, double a, double b = 0.0, double c = 0.0) {
  char buf[160];
  std::snprintf(buf, sizeof(buf), format, a, b, c);
  return buf;
}

bool InRange(double v, double lo, double hi) { return std::isfinite(v) && v > lo && v <= hi; }

}  // namespace

const char* StreamName(Stream s) {
  switch (s) {
    case Stream::kImu: return "imu";
    case Stream::kMagnetometer: return "magnetometer";
    case Stream::kGnss: return "gnss";
    case Stream::kVio: return "vio";
    case Stream::kCamera: return "camera";
    case Stream::kGripper: return "gripper";
    case Stream::kBattery: return "battery";
  }
  return "?";
}

std::string PreflightOptions::Validate() const {
  for (int i = 0; i < kStreams; ++i) {
    if (!(std::isfinite(min_rate_hz[i]) && min_rate_hz[i] >= 0.0 && min_rate_hz[i] <= 10000.0)) {
      return std::string("min_") + StreamName(static_cast<Stream>(i)) + "_hz: expected [0, 10000] Hz";
    }
  }
  if (!InRange(window_s, 0.0, 10.0)) return "window_s: expected (0, 10] s";
  if (!InRange(estimator_timeout_s, 0.0, 60.0)) return "estimator_timeout_s: expected (0, 60] s";
  if (min_gnss_status < -1 || min_gnss_status > 2) return "min_gnss_status: expected -1, 0, 1 or 2 (NavSatStatus)";
  if (!std::isfinite(max_gnss_sigma_m) || max_gnss_sigma_m > 100.0) return "max_gnss_sigma_m: expected <= 100 m (<= 0: off)";
  if (!InRange(fcu_timeout_s, 0.0, 60.0)) return "fcu_timeout_s: expected (0, 60] s";
  return "";
}

PreflightChecker::PreflightChecker(const PreflightOptions& options) : options_(options) {}

void PreflightChecker::OnSample(Stream s, int64_t now_ns) {
  if (first_ns_ < 0) first_ns_ = now_ns;
  auto& q = samples_[static_cast<int>(s)];
  q.push_back(now_ns);
  // Keep only the window (bounded by the rate: a flood cannot grow it past one window).
  const int64_t window_ns = static_cast<int64_t>(options_.window_s * 1e9);
  while (!q.empty() && q.front() < now_ns - window_ns) q.pop_front();
}

void PreflightChecker::OnEstimator(int64_t now_ns, const EstimatorInput& e) {
  if (first_ns_ < 0) first_ns_ = now_ns;
  estimator_ns_ = now_ns;
  estimator_ = e;
}

void PreflightChecker::OnGnss(int64_t now_ns, const GnssInput& g) {
  OnSample(Stream::kGnss, now_ns);
  gnss_ns_ = now_ns;
  gnss_ = g;
}

void PreflightChecker::OnFcu(int64_t now_ns, const FcuInput& f) {
  if (first_ns_ < 0) first_ns_ = now_ns;
  fcu_ns_ = now_ns;
  fcu_ = f;
}

PreflightReport PreflightChecker::Evaluate(int64_t now_ns) {
  PreflightReport r;
  const int64_t window_ns = static_cast<int64_t>(options_.window_s * 1e9);
  const bool window_full = first_ns_ >= 0 && now_ns - first_ns_ >= window_ns;
  for (int i = 0; i < kStreams; ++i) {
    const double min_hz = options_.min_rate_hz[i];
    if (min_hz <= 0.0) continue;
    ++r.checks;
    auto& q = samples_[i];
    while (!q.empty() && q.front() < now_ns - window_ns) q.pop_front();
    const double hz = static_cast<double>(q.size()) / options_.window_s;
    const char* name = StreamName(static_cast<Stream>(i));
    if (!window_full) {
      r.failures.push_back(std::string(name) + Fmt(": not judged yet (less than %.1f s of inputs)", options_.window_s));
    } else if (hz < min_hz) {
      r.failures.push_back(std::string(name) +
                           (q.empty() ? Fmt(": nothing for %.1f s, needs >= %g Hz", options_.window_s, min_hz)
                                      : Fmt(": %.1f Hz over the last %.1f s, needs >= %g Hz", hz, options_.window_s, min_hz)));
    }
  }
  if (options_.require_estimator_nominal) {
    ++r.checks;
    const double age_s = estimator_ns_ < 0 ? -1.0 : (now_ns - estimator_ns_) * 1e-9;
    if (estimator_ns_ < 0 || age_s > options_.estimator_timeout_s) {
      r.failures.push_back(estimator_ns_ < 0 ? std::string("estimator: no status")
                                             : Fmt("estimator: status %.1f s old, needs <= %.1f s", age_s,
                                                   options_.estimator_timeout_s));
    } else if (!estimator_.nominal) {
      r.failures.push_back("estimator: " + (estimator_.health.empty() ? std::string("not nominal") : estimator_.health) +
                           ", needs nominal");
    }
  }
  if (options_.min_gnss_status > -1 || options_.max_gnss_sigma_m > 0.0) {
    ++r.checks;
    if (gnss_ns_ < 0) {
      r.failures.push_back("gnss fix: none received");
    } else if (gnss_.status < options_.min_gnss_status) {
      r.failures.push_back(Fmt("gnss fix: status %.0f, needs >= %.0f (2: RTK)", gnss_.status, options_.min_gnss_status));
    } else if (options_.max_gnss_sigma_m > 0.0 && !(gnss_.sigma_h_m >= 0.0 && gnss_.sigma_h_m <= options_.max_gnss_sigma_m)) {
      r.failures.push_back(gnss_.sigma_h_m < 0.0
                               ? Fmt("gnss fix: accuracy unknown, needs <= %.3f m", options_.max_gnss_sigma_m)
                               : Fmt("gnss fix: %.3f m horizontal 1-sigma, needs <= %.3f m (RTK fixed)", gnss_.sigma_h_m,
                                     options_.max_gnss_sigma_m));
    }
  }
  if (options_.require_fcu) {
    ++r.checks;
    const double age_s = fcu_ns_ < 0 ? -1.0 : (now_ns - fcu_ns_) * 1e-9;
    if (fcu_ns_ < 0 || age_s > options_.fcu_timeout_s) {
      r.failures.push_back(fcu_ns_ < 0 ? std::string("fcu: no status")
                                       : Fmt("fcu: status %.1f s old, needs <= %.1f s", age_s, options_.fcu_timeout_s));
    } else if (!fcu_.connected) {
      r.failures.push_back("fcu: not connected (its own status does not arrive)");
    } else if (fcu_.failsafe) {
      r.failures.push_back("fcu: in failsafe (" + fcu_.mode + ")");
    } else if (options_.require_fcu_preflight && !fcu_.fcu_preflight_pass) {
      r.failures.push_back("fcu: its own pre-flight checks fail");
    }
  }
  r.ok = r.failures.empty();
  return r;
}

}  // namespace magpie::preflight
