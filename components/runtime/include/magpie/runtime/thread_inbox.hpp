// Work a component's own thread (a driver's device reader) hands to the component's executor,
// announced the way a DDS listener announces a sample: run at once on the announcing thread when
// the executor is parked (inline dispatch), else marked ready and the executor woken. The
// executor then calls `take` on its thread, like a subscription's dispatch: one item per call,
// false when nothing is left. Add it with Executor::AddWaitable before announcing, remove it
// before it is destroyed.
#pragma once

#include <functional>
#include <utility>

#include "magpie/runtime/executor.hpp"

namespace magpie::runtime {

class ThreadInbox final : public Waitable {
 public:
  explicit ThreadInbox(std::function<bool()> take) : take_(std::move(take)) {}
  bool TakeAndDispatch() override { return take_(); }
  // From the component's thread, after it queued something for `take`.
  void Announce(Executor& executor) {
    if (executor.TryDispatchInline(this)) return;
    ready.store(true);
    executor.Notify();
  }

 private:
  std::function<bool()> take_;
};

}  // namespace magpie::runtime
