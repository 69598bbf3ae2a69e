#include "magpie/runtime/component.hpp"

#include <stdexcept>

#include "magpie/runtime/context.hpp"
#include "magpie/runtime/executor.hpp"

namespace magpie::runtime {

const char* ToString(LifecycleState state) {
  switch (state) {
    case LifecycleState::kUnconfigured:
      return "unconfigured";
    case LifecycleState::kInactive:
      return "inactive";
    case LifecycleState::kActive:
      return "active";
    case LifecycleState::kFinalized:
      return "finalized";
  }
  return "?";
}

Component::~Component() { DestroyEntities(); }

void Component::Bind(Context& context, std::string name, GivenParameters parameters) {
  context_ = &context;
  name_ = std::move(name);
  given_ = std::move(parameters);
  parameters_ = Parameters(given_);
  log_ = Logger(context.agent_id() + "." + name_, &context.clock());
}

Context& Component::context() {
  if (context_ == nullptr) throw std::logic_error("component used before Bind()");
  return *context_;
}

const std::string& Component::agent_id() const {
  static const std::string kNone;
  return context_ ? context_->agent_id() : kNone;
}

const Clock& Component::clock() const { return context_->executor().clock(); }
int64_t Component::NowNs() const { return clock().NowNs(); }
std::string Component::AgentTopic(const std::string& name) const {
  return context_->AgentTopic(name);
}
std::string Component::SwarmTopic(const std::string& name) { return Context::SwarmTopic(name); }
void Component::RequestShutdown() { context_->executor().Shutdown(); }

std::shared_ptr<Timer> Component::CreateTimer(double period_s, std::function<void()> callback) {
  if (!(period_s > 0.0)) {
    throw std::invalid_argument(name_ + ": timer period must be > 0 s, got " +
                                std::to_string(period_s));
  }
  Executor& executor = context().executor();
  auto state = executor.AddTimer(SToNs(period_s), std::move(callback),
                                 [this] { return active_.load(); });
  return Track(std::make_shared<Timer>(executor, std::move(state)));
}

void Component::DestroyEntities() {
  // Reverse creation order: subscriptions and timers created last go first.
  for (auto it = entities_.rbegin(); it != entities_.rend(); ++it) (*it)->Destroy();
  entities_.clear();
}

bool Component::RunTransition(CallbackReturn (Component::*callback)(), const char* what,
                           LifecycleState from, LifecycleState to, std::string* error) {
  auto set_error = [&](const std::string& m) {
    if (error) *error = name_ + ": " + what + ": " + m;
  };
  if (context_ == nullptr) {
    set_error("not bound to a container");
    return false;
  }
  if (state_ != from) {
    set_error(std::string("not possible from state ") + ToString(state_));
    return false;
  }
  CallbackReturn result = CallbackReturn::kError;
  std::string reason;
  try {
    if (to == LifecycleState::kActive) active_.store(true);  // publishers may run in OnActivate
    result = (this->*callback)();
  } catch (const std::exception& e) {
    reason = e.what();
  }
  switch (result) {
    case CallbackReturn::kSuccess:
      state_ = to;
      active_.store(to == LifecycleState::kActive);
      if (to == LifecycleState::kUnconfigured) DestroyEntities();
      return true;
    case CallbackReturn::kFailure:
      active_.store(from == LifecycleState::kActive);
      if (from == LifecycleState::kUnconfigured) DestroyEntities();
      set_error(reason.empty() ? "failed" : reason);
      return false;
    case CallbackReturn::kError:
      active_.store(false);
      DestroyEntities();
      state_ = LifecycleState::kFinalized;
      set_error(reason.empty() ? "error" : reason);
      return false;
  }
  return false;
}

bool Component::Configure(std::string* error) {
  // Parameters are declared anew on each attempt.
  if (state_ == LifecycleState::kUnconfigured) parameters_ = Parameters(given_);
  return RunTransition(&Component::OnConfigure, "configure", LifecycleState::kUnconfigured,
                    LifecycleState::kInactive, error);
}
bool Component::Activate(std::string* error) {
  return RunTransition(&Component::OnActivate, "activate", LifecycleState::kInactive,
                    LifecycleState::kActive, error);
}
bool Component::Deactivate(std::string* error) {
  return RunTransition(&Component::OnDeactivate, "deactivate", LifecycleState::kActive,
                    LifecycleState::kInactive, error);
}
bool Component::Cleanup(std::string* error) {
  return RunTransition(&Component::OnCleanup, "cleanup", LifecycleState::kInactive,
                    LifecycleState::kUnconfigured, error);
}

void Component::Shutdown() {
  std::string error;
  if (state_ == LifecycleState::kActive && !Deactivate(&error)) log_.Warn() << error;
  if (state_ == LifecycleState::kInactive && !Cleanup(&error)) log_.Warn() << error;
  active_.store(false);
  DestroyEntities();
  state_ = LifecycleState::kFinalized;
}

}  // namespace magpie::runtime
