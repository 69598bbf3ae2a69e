// The single-threaded executor of a container: every subscription callback and timer of every
// component it serves runs one at a time, so component code needs no locks. DDS listener threads
// mark a subscription ready and wake the executor thread, except in wall-clock Spin() (below).
//
// Inline dispatch (wall-clock Spin() only, on by default): a listener thread that finds the
// executor parked between callbacks runs the subscription's callbacks itself, holding the
// executor's dispatch lock, instead of waking the executor thread. Callbacks stay serialised
// (the executor thread holds the same lock whenever it runs one), but may run on a DDS thread;
// this saves one thread wake-up per sample from another process (~40 us on the 2-core
// machine, see docs/architecture.md). Never in lockstep or with a simulated clock, so simulated
// runs stay deterministic; never nested (a callback that publishes to a subscriber in the same
// process marks it ready instead).
//
// Lockstep mode (SpinLockstep) is the simulator's: with a SimClock it runs every callback that is
// ready at the current instant, including callbacks triggered by samples published by those
// callbacks (same-process delivery is synchronous in Fast DDS), and only when nothing is left
// advances the clock to the earliest timer deadline. The result is deterministic for a given
// set of components and seeds, and as fast as the machine allows.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <vector>

#include "magpie/runtime/clock.hpp"

namespace magpie::runtime {

// Something with data to take: a subscription.
class Waitable {
 public:
  virtual ~Waitable() = default;
  // Takes one sample and dispatches it. Returns false when nothing was there to take.
  virtual bool TakeAndDispatch() = 0;
  // When something held back (e.g. delayed by the WiFi emulation) becomes due; nullopt: nothing.
  // The executor wakes for it like for a timer deadline.
  virtual std::optional<int64_t> NextDueNs() const { return std::nullopt; }
  // Set by the DDS listener thread, cleared by the executor before it drains.
  std::atomic<bool> ready{false};
};

struct TimerState {
  int64_t period_ns = 0;
  int64_t next_ns = 0;         // next deadline on the executor's clock
  uint64_t order = 0;          // creation order: ties at one instant fire in this order
  std::function<void()> callback;
  std::function<bool()> enabled;  // e.g. "owner is active"; empty = always
  uint64_t fired = 0;
  uint64_t skipped = 0;        // deadlines missed (wall clock overrun) and not caught up
  bool cancelled = false;
};

class Executor {
 public:
  explicit Executor(Clock& clock) : clock_(clock) {}
  Executor(const Executor&) = delete;
  Executor& operator=(const Executor&) = delete;

  Clock& clock() { return clock_; }

  void AddWaitable(Waitable* w);
  void RemoveWaitable(Waitable* w);
  // First deadline is now + period (or `first_ns` when given).
  std::shared_ptr<TimerState> AddTimer(int64_t period_ns, std::function<void()> callback,
                                       std::function<bool()> enabled = {},
                                       std::optional<int64_t> first_ns = std::nullopt);
  void RemoveTimer(const std::shared_ptr<TimerState>& t);

  // Thread-safe: called by listeners when data arrives.
  void Notify();
  // Thread-safe, for DDS listeners: runs `w`'s callbacks now on the calling thread if inline
  // dispatch is enabled, Spin() is parked between callbacks and the calling thread is not inside
  // a callback already. Returns false if it did not (the caller then marks `w` ready and calls
  // Notify()).
  bool TryDispatchInline(Waitable* w);
  // Inline dispatch on (default) or off; takes effect at the next Spin().
  void SetInlineDispatch(bool enabled) { inline_dispatch_allowed_ = enabled; }
  uint64_t inline_dispatches() const { return inline_dispatches_.load(); }
  // Thread-safe and async-signal-safe (a lock-free store): makes Spin* return soon.
  void Shutdown() { shutdown_.store(true); }
  bool IsShutdown() const { return shutdown_.load(); }
  void ResetShutdown() { shutdown_.store(false); }

  // Runs every ready subscription callback and due timer until nothing is ready. Returns true if
  // anything ran.
  bool SpinSome();
  // Until Shutdown(): runs callbacks as they become ready, sleeping between them (wall clock: until
  // the next deadline; sim clock: until new data, e.g. an rt/clock sample).
  void Spin();
  // Lockstep with a SimClock this executor may advance (see top). Returns when the clock reaches
  // `until_ns`, on Shutdown(), when `stop` returns true (checked after each instant), or when no
  // timer is left. Returns the number of instants processed.
  uint64_t SpinLockstep(SimClock& clock, int64_t until_ns, const std::function<bool()>& stop = {});

  // Lockstep paced to `factor` x wall time (factor <= 0: as fast as possible, = SpinLockstep).
  // While simulated time is ahead of the pace it keeps taking data (e.g. commands from other
  // processes) and sleeps briefly. Returns like SpinLockstep; `stop` is checked once per instant.
  uint64_t SpinLockstepPaced(SimClock& clock, int64_t until_ns, double factor,
                             const std::function<bool()>& stop = {});

  // Earliest pending timer deadline or due held sample.
  std::optional<int64_t> NextDeadlineNs() const;
  uint64_t callbacks_run() const { return callbacks_run_; }

 private:
  bool DrainWaitables();
  bool FireDueTimers();

  Clock& clock_;
  std::vector<Waitable*> waitables_;
  std::vector<std::shared_ptr<TimerState>> timers_;
  uint64_t next_timer_order_ = 0;
  uint64_t callbacks_run_ = 0;
  std::atomic<bool> shutdown_{false};
  // Held by whichever thread runs callbacks: the executor thread while it spins (released only
  // while it sleeps) or a listener thread dispatching inline. Lock order: dispatch, then wake.
  std::mutex dispatch_mutex_;
  bool inline_dispatch_allowed_ = true;
  std::atomic<bool> inline_enabled_{false};  // written under dispatch_mutex_
  std::atomic<uint64_t> inline_dispatches_{0};
  std::mutex wake_mutex_;
  std::condition_variable wake_cv_;
  bool wake_pending_ = false;
};

}  // namespace magpie::runtime
