// The base of every magpie component (rclcpp_components' shape, on Fast DDS directly).
//
// Lifecycle (as ROS 2 managed nodes):
//
//   Unconfigured --Configure--> Inactive --Activate--> Active
//        ^                        |  ^                   |
//        +-------Cleanup----------+  +----Deactivate-----+
//
// Each On*() callback returns:
//   kSuccess  the transition happens;
//   kFailure  the transition does not happen, the component stays where it was (for Configure,
//             entities it created are destroyed) and may be asked again;
//   kError    the component is broken: its entities are destroyed and it is Finalized.
// An exception thrown by a callback (e.g. ParameterError) counts as kError, with its message as
// the reason. Subscription callbacks and timers only run while Active; publishers drop (and count)
// samples while not Active. Cleanup (and Finalized) destroys every entity the component created,
// whether or not the component still holds it, so no entity outlives the participant.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <type_traits>
#include <vector>

#include "magpie/runtime/clock.hpp"
#include "magpie/runtime/entities.hpp"
#include "magpie/runtime/log.hpp"
#include "magpie/runtime/parameters.hpp"

namespace magpie::runtime {

class Context;

enum class CallbackReturn { kSuccess, kFailure, kError };
enum class LifecycleState { kUnconfigured, kInactive, kActive, kFinalized };
const char* ToString(LifecycleState state);

class Component {
 public:
  Component() = default;
  virtual ~Component();
  Component(const Component&) = delete;
  Component& operator=(const Component&) = delete;

  // --- Called by the container (or a test) --------------------------------------------------
  // Attaches the component to a participant, with its instance name and configured parameters.
  void Bind(Context& context, std::string name, GivenParameters parameters = {});
  // Each returns true if the transition happened; otherwise `error` says why.
  bool Configure(std::string* error = nullptr);
  bool Activate(std::string* error = nullptr);
  bool Deactivate(std::string* error = nullptr);
  bool Cleanup(std::string* error = nullptr);
  // Whatever the state: deactivate and clean up as far as possible, then Finalized.
  void Shutdown();

  LifecycleState state() const { return state_; }
  const std::string& name() const { return name_; }
  const std::string& agent_id() const;
  const Parameters& parameters() const { return parameters_; }

 protected:
  virtual CallbackReturn OnConfigure() { return CallbackReturn::kSuccess; }
  virtual CallbackReturn OnActivate() { return CallbackReturn::kSuccess; }
  virtual CallbackReturn OnDeactivate() { return CallbackReturn::kSuccess; }
  virtual CallbackReturn OnCleanup() { return CallbackReturn::kSuccess; }

  // --- For the component's own use (from OnConfigure on) ----------------------------------
  template <class T>
  std::shared_ptr<Publisher<T>> CreatePublisher(const std::string& topic_name,
                                                const std::string& qos_profile) {
    return Track(std::make_shared<Publisher<T>>(context(), topic_name, qos_profile, &active_));
  }
  // `callback` is void(const T&) or void(const T&, const MessageInfo&).
  template <class T, class F>
  std::shared_ptr<Subscription<T>> CreateSubscription(const std::string& topic_name,
                                                      const std::string& qos_profile,
                                                      F&& callback) {
    typename Subscription<T>::Callback cb;
    if constexpr (std::is_invocable_v<F, const T&, const MessageInfo&>) {
      cb = std::forward<F>(callback);
    } else {
      cb = [f = std::forward<F>(callback)](const T& m, const MessageInfo&) { f(m); };
    }
    return Track(
        std::make_shared<Subscription<T>>(context(), topic_name, qos_profile, &active_, cb));
  }
  // Fires every `period_s` of this component's clock while Active.
  std::shared_ptr<Timer> CreateTimer(double period_s, std::function<void()> callback);

  template <class T>
  T DeclareParameter(const std::string& name, const T& default_value,
                     const ParameterSpec& spec = {}) {
    return parameters_.Declare<T>(name, default_value, spec);
  }

  const Clock& clock() const;
  int64_t NowNs() const;
  const Logger& log() const { return log_; }
  // "rt/<agent>/<name>" and "rt/swarm/<name>".
  std::string AgentTopic(const std::string& name) const;
  static std::string SwarmTopic(const std::string& name);
  // Asks the container to stop (e.g. a one-shot tool component that is done).
  void RequestShutdown();
  Context& context();

 private:
  template <class E>
  std::shared_ptr<E> Track(std::shared_ptr<E> entity) {
    entities_.push_back(entity);
    return entity;
  }
  void DestroyEntities();
  bool RunTransition(CallbackReturn (Component::*callback)(), const char* what,
                  LifecycleState from, LifecycleState to, std::string* error);

  Context* context_ = nullptr;
  std::string name_;
  GivenParameters given_;
  Parameters parameters_;
  Logger log_;
  LifecycleState state_ = LifecycleState::kUnconfigured;
  std::atomic<bool> active_{false};
  std::vector<std::shared_ptr<EntityBase>> entities_;
};

}  // namespace magpie::runtime
