// Rate and bandwidth of a topic over a sliding window of arrivals, as `ros2 topic hz` / `bw`
// print them. Plain C++, no DDS.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <algorithm>
#include <deque>

namespace magpie::spy {

struct RateSummary {
  size_t samples = 0;        // arrivals in the window
  double rate_hz = 0.0;      // (samples - 1) / (last - first)
  double min_s = 0.0, max_s = 0.0, stddev_s = 0.0;  // of the intervals
  double bytes_per_s = 0.0;  // payload bytes over the window's span
  double mean_bytes = 0.0;
};

class RateWindow {
 public:
  explicit RateWindow(size_t window = 10000) : window_(window < 2 ? 2 : window) {}
  void Add(int64_t t_ns, size_t bytes) {
    arrivals_.push_back({t_ns, bytes});
    while (arrivals_.size() > window_) arrivals_.pop_front();
  }
  RateSummary Summary() const {
    RateSummary s;
    s.samples = arrivals_.size();
    if (s.samples < 2) return s;
    const double span = 1e-9 * static_cast<double>(arrivals_.back().t_ns - arrivals_.front().t_ns);
    double sum = 0.0, sum2 = 0.0, total_bytes = 0.0;
    s.min_s = 1e300;
    for (size_t i = 0; i < arrivals_.size(); ++i) {
      total_bytes += static_cast<double>(arrivals_[i].bytes);
      if (i == 0) continue;
      const double dt = 1e-9 * static_cast<double>(arrivals_[i].t_ns - arrivals_[i - 1].t_ns);
      sum += dt;
      sum2 += dt * dt;
      s.min_s = dt < s.min_s ? dt : s.min_s;
      s.max_s = dt > s.max_s ? dt : s.max_s;
    }
    const double n = static_cast<double>(s.samples - 1);
    const double mean = sum / n;
    s.stddev_s = std::sqrt(std::max(0.0, sum2 / n - mean * mean));
    s.rate_hz = span > 0.0 ? n / span : 0.0;
    s.bytes_per_s = span > 0.0 ? total_bytes / span : 0.0;
    s.mean_bytes = total_bytes / static_cast<double>(s.samples);
    return s;
  }

 private:
  struct Arrival {
    int64_t t_ns;
    size_t bytes;
  };
  size_t window_;
  std::deque<Arrival> arrivals_;
};

}  // namespace magpie::spy
