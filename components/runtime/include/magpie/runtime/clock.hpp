// Time for components: wall time on hardware, simulated time in the simulator.
// Components never read std::chrono clocks themselves; they ask their Clock.
#pragma once

#include <atomic>
#include <cstdint>

namespace magpie::runtime {

constexpr int64_t kNsPerS = 1'000'000'000;

inline double NsToS(int64_t ns) { return static_cast<double>(ns) * 1e-9; }
inline int64_t SToNs(double s) { return static_cast<int64_t>(s * 1e9 + (s >= 0 ? 0.5 : -0.5)); }

class Clock {
 public:
  virtual ~Clock() = default;
  // Current time in nanoseconds: since the Unix epoch for WallClock, since the start of the
  // simulation for SimClock.
  virtual int64_t NowNs() const = 0;
  virtual bool IsSimulated() const = 0;
};

// The system clock (stamps comparable across hosts synchronised by NTP/PTP).
class WallClock final : public Clock {
 public:
  int64_t NowNs() const override;
  bool IsSimulated() const override { return false; }
};

// Simulated time: set by the simulator (or by rt/clock samples), never goes backwards.
class SimClock final : public Clock {
 public:
  explicit SimClock(int64_t start_ns = 0) : now_ns_(start_ns) {}
  int64_t NowNs() const override { return now_ns_.load(std::memory_order_acquire); }
  bool IsSimulated() const override { return true; }
  // Returns false (and leaves the clock unchanged) if `t_ns` is before the current time.
  bool Set(int64_t t_ns);

 private:
  std::atomic<int64_t> now_ns_;
};

}  // namespace magpie::runtime
