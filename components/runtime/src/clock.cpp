#include "magpie/runtime/clock.hpp"

#include <chrono>

namespace magpie::runtime {

int64_t WallClock::NowNs() const {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

bool SimClock::Set(int64_t t_ns) {
  int64_t current = now_ns_.load(std::memory_order_acquire);
  while (t_ns >= current) {
    if (now_ns_.compare_exchange_weak(current, t_ns, std::memory_order_acq_rel)) return true;
  }
  return false;
}

}  // namespace magpie::runtime
