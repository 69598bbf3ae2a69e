#include "magpie/runtime/executor.hpp"

#include <algorithm>
#include <chrono>
#include <thread>

namespace magpie::runtime {
namespace {
// Longest sleep between checks of the shutdown flag (set from signal handlers without locking).
constexpr auto kMaxSleep = std::chrono::milliseconds(50);
// Set while this thread runs callbacks of some executor (no nested inline dispatch: a callback
// publishing to a subscriber in the same process must not try_lock a mutex its thread holds).
thread_local bool tl_in_callbacks = false;

struct InCallbacks {
  InCallbacks() { tl_in_callbacks = true; }
  ~InCallbacks() { tl_in_callbacks = false; }
};
}  // namespace

void Executor::AddWaitable(Waitable* w) { waitables_.push_back(w); }

void Executor::RemoveWaitable(Waitable* w) {
  waitables_.erase(std::remove(waitables_.begin(), waitables_.end(), w), waitables_.end());
}

std::shared_ptr<TimerState> Executor::AddTimer(int64_t period_ns, std::function<void()> callback,
                                               std::function<bool()> enabled,
                                               std::optional<int64_t> first_ns) {
  auto t = std::make_shared<TimerState>();
  t->period_ns = period_ns;
  t->next_ns = first_ns ? *first_ns : clock_.NowNs() + period_ns;
  t->order = next_timer_order_++;
  t->callback = std::move(callback);
  t->enabled = std::move(enabled);
  timers_.push_back(t);
  return t;
}

void Executor::RemoveTimer(const std::shared_ptr<TimerState>& t) {
  t->cancelled = true;
  timers_.erase(std::remove(timers_.begin(), timers_.end(), t), timers_.end());
}

void Executor::Notify() {
  {
    std::lock_guard<std::mutex> lock(wake_mutex_);
    wake_pending_ = true;
  }
  wake_cv_.notify_one();
}

bool Executor::TryDispatchInline(Waitable* w) {
  if (tl_in_callbacks || !inline_enabled_.load(std::memory_order_relaxed)) return false;
  std::unique_lock<std::mutex> dispatch(dispatch_mutex_, std::try_to_lock);
  if (!dispatch.owns_lock()) return false;
  // Re-checked under the lock: Spin() clears it (holding the lock) before it returns, and the
  // subscription may have been destroyed since (destruction holds the lock too).
  if (!inline_enabled_.load() ||
      std::find(waitables_.begin(), waitables_.end(), w) == waitables_.end()) {
    return false;
  }
  InCallbacks in_callbacks;
  // Drop a stale ready flag: what it announced is taken here.
  w->ready.store(false);
  while (w->TakeAndDispatch()) ++callbacks_run_;
  inline_dispatches_.fetch_add(1, std::memory_order_relaxed);
  // A sample held back for later: the parked executor must recompute when to wake.
  if (w->NextDueNs()) Notify();
  // A callback may have asked the executor to stop: wake it so Spin() returns.
  if (IsShutdown()) Notify();
  return true;
}

bool Executor::DrainWaitables() {
  bool any = false;
  bool progress = true;
  const int64_t now = clock_.NowNs();
  // Index loop: a callback may create or destroy subscriptions.
  while (progress) {
    progress = false;
    for (size_t i = 0; i < waitables_.size(); ++i) {
      Waitable* w = waitables_[i];
      const bool was_ready = w->ready.exchange(false);
      const std::optional<int64_t> due = w->NextDueNs();
      if (!was_ready && !(due && *due <= now)) continue;
      while (i < waitables_.size() && waitables_[i] == w && w->TakeAndDispatch()) {
        ++callbacks_run_;
        progress = true;
        any = true;
      }
    }
  }
  return any;
}

bool Executor::FireDueTimers() {
  const int64_t now = clock_.NowNs();
  std::vector<std::shared_ptr<TimerState>> due;
  for (const auto& t : timers_) {
    if (t->next_ns <= now) due.push_back(t);
  }
  if (due.empty()) return false;
  std::sort(due.begin(), due.end(), [](const auto& a, const auto& b) {
    return a->next_ns != b->next_ns ? a->next_ns < b->next_ns : a->order < b->order;
  });
  for (const auto& t : due) {
    if (t->cancelled) continue;
    // Next deadline first, so a callback may cancel or inspect its own timer.
    t->next_ns += t->period_ns;
    if (t->next_ns <= now) {
      // Overrun (wall clock): skip the missed deadlines rather than firing a burst.
      const int64_t missed = (now - t->next_ns) / t->period_ns + 1;
      t->skipped += static_cast<uint64_t>(missed);
      t->next_ns += missed * t->period_ns;
    }
    if (t->enabled && !t->enabled()) continue;
    ++t->fired;
    ++callbacks_run_;
    t->callback();
  }
  return true;
}

bool Executor::SpinSome() {
  bool any = false;
  for (;;) {
    bool data = DrainWaitables();
    bool timers = FireDueTimers();
    if (!data && !timers) break;
    any = true;
  }
  return any;
}

std::optional<int64_t> Executor::NextDeadlineNs() const {
  std::optional<int64_t> next;
  for (const auto& t : timers_) {
    if (!next || t->next_ns < *next) next = t->next_ns;
  }
  for (const Waitable* w : waitables_) {
    const std::optional<int64_t> due = w->NextDueNs();
    if (due && (!next || *due < *next)) next = due;
  }
  return next;
}

void Executor::Spin() {
  std::unique_lock<std::mutex> dispatch(dispatch_mutex_);
  inline_enabled_.store(inline_dispatch_allowed_ && !clock_.IsSimulated());
  while (!IsShutdown()) {
    {
      InCallbacks in_callbacks;
      SpinSome();
    }
    // A callback may have asked to stop: do not sleep on it.
    if (IsShutdown()) break;
    std::unique_lock<std::mutex> lock(wake_mutex_);
    if (wake_pending_) {
      wake_pending_ = false;
      continue;
    }
    std::chrono::nanoseconds sleep = kMaxSleep;
    if (!clock_.IsSimulated()) {
      if (auto next = NextDeadlineNs()) {
        const int64_t dt = *next - clock_.NowNs();
        sleep = std::min<std::chrono::nanoseconds>(kMaxSleep, std::chrono::nanoseconds(dt));
        if (dt <= 0) continue;
      }
    }
    // Parked: listener threads may dispatch inline while the dispatch lock is free.
    dispatch.unlock();
    wake_cv_.wait_for(lock, sleep, [this] { return wake_pending_ || IsShutdown(); });
    wake_pending_ = false;
    lock.unlock();  // lock order: dispatch before wake
    dispatch.lock();
  }
  inline_enabled_.store(false);
}

uint64_t Executor::SpinLockstep(SimClock& clock, int64_t until_ns,
                                const std::function<bool()>& stop) {
  uint64_t instants = 0;
  while (!IsShutdown()) {
    SpinSome();
    ++instants;
    if (stop && stop()) break;
    auto next = NextDeadlineNs();
    if (!next || clock.NowNs() >= until_ns) break;
    clock.Set(std::min(*next, until_ns));
  }
  return instants;
}

uint64_t Executor::SpinLockstepPaced(SimClock& clock, int64_t until_ns, double factor,
                                     const std::function<bool()>& stop) {
  if (factor <= 0.0) return SpinLockstep(clock, until_ns, stop);
  bool stopped = false;
  const std::function<bool()> checked = [&] { return stopped = stop && stop(); };
  const auto wall_start = std::chrono::steady_clock::now();
  const int64_t sim_start = clock.NowNs();
  uint64_t instants = 0;
  while (!IsShutdown() && !stopped && clock.NowNs() < until_ns) {
    const double wall_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
    const int64_t target = std::min(until_ns, sim_start + SToNs(wall_s * factor));
    if (clock.NowNs() < target) {
      instants += SpinLockstep(clock, target, checked);
    } else {
      SpinSome();
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
  }
  return instants;
}

}  // namespace magpie::runtime
