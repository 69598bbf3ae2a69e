// Typed publishers, subscriptions and timers. The templates are thin: all DDS work happens in the
// non-template bases (entities.cpp), so components do not compile Fast DDS's heavy headers.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>

#include "magpie/runtime/executor.hpp"

namespace eprosima::fastdds::dds {
class DataReader;
class DataWriter;
class Topic;
class TopicDataType;
}  // namespace eprosima::fastdds::dds

namespace magpie::msgs {
// Specialised for every IDL type by the generated <pkg/msg/type.hpp> headers.
template <class T>
struct PubSubTypeOf;
}  // namespace magpie::msgs

namespace magpie::runtime {

class Context;
class LinkEmulator;
struct LinkStats;

// What a reader rejected: samples that failed their type's check (magpie/cdr/sample_check.hpp)
// or could not be deserialised (guarded_type.hpp).
struct Rejections {
  uint64_t malformed = 0;
  std::string last_reason;  // "field tracks has 100000 elements, more than its bound 64"
};

// Metadata of a received sample.
struct MessageInfo {
  int64_t source_timestamp_ns = 0;     // writer's clock when written (wall time)
  int64_t reception_timestamp_ns = 0;  // reader's clock when received (wall time)
  std::array<uint8_t, 12> writer_prefix{};  // the writing participant's GUID prefix
};

class EntityBase {
 public:
  virtual ~EntityBase() = default;
  // Deletes the DDS entities now (idempotent). Later calls on the entity are counted no-ops.
  virtual void Destroy() = 0;
};

class PublisherBase : public EntityBase {
 public:
  // Throws std::runtime_error naming the topic and profile if the writer cannot be created.
  PublisherBase(Context& context, const std::string& topic_name,
                eprosima::fastdds::dds::TopicDataType* type, const std::string& qos_profile,
                const std::atomic<bool>* active);
  ~PublisherBase() override;
  void Destroy() override;

  const std::string& topic_name() const { return topic_name_; }
  const std::string& qos_profile() const { return qos_profile_; }
  uint64_t published() const { return published_; }
  // Samples not sent: the owner was not active, the writer was destroyed, or write() failed.
  uint64_t dropped() const { return dropped_; }
  // Readers currently matched (local and remote).
  int matched_readers() const;
  eprosima::fastdds::dds::DataWriter* writer() { return writer_; }

 protected:
  bool WriteRaw(const void* sample);

 private:
  Context* context_;
  std::string topic_name_;
  std::string qos_profile_;
  const std::atomic<bool>* active_;
  eprosima::fastdds::dds::Topic* topic_ = nullptr;
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
  uint64_t published_ = 0;
  uint64_t dropped_ = 0;
};

template <class T>
class Publisher final : public PublisherBase {
 public:
  Publisher(Context& context, const std::string& topic_name, const std::string& qos_profile,
            const std::atomic<bool>* active)
      : PublisherBase(context, topic_name, new typename msgs::PubSubTypeOf<T>::type(), qos_profile,
                      active) {}
  // Returns false (counted in dropped()) if the sample was not sent.
  bool Publish(const T& message) { return WriteRaw(&message); }
};

class SubscriptionBase : public EntityBase, public Waitable {
 public:
  SubscriptionBase(Context& context, const std::string& topic_name,
                   eprosima::fastdds::dds::TopicDataType* type, const std::string& qos_profile,
                   const std::atomic<bool>* active);
  ~SubscriptionBase() override;
  void Destroy() override;

  const std::string& topic_name() const { return topic_name_; }
  const std::string& qos_profile() const { return qos_profile_; }
  uint64_t received() const { return received_; }
  // Samples taken while the owner was not active (discarded, not delivered).
  uint64_t dropped_inactive() const { return dropped_inactive_; }
  int matched_writers() const;
  // Samples dropped because they failed their type's check or could not be deserialised
  // (guarded_type.hpp), and why the last one was.
  const Rejections& rejections() const { return rejections_; }
  eprosima::fastdds::dds::DataReader* reader() { return reader_; }
  // WiFi emulation of this reader (link_emulation.hpp); nullptr when its topic is not emulated.
  const LinkEmulator* link() const { return link_.get(); }

 protected:
  enum class Take { kNone, kData, kNoData, kLost };
  // Deserialises the next sample into `sample`. kNoData: a sample without data (e.g. an instance
  // disposed), already consumed. kLost: dropped by the WiFi emulation (counted). With kData,
  // `due_ns` is when the sample may be handed over (later than now when the emulation delays it).
  Take TakeRaw(void* sample, MessageInfo* info, int64_t* due_ns);
  int64_t NowNs() const;
  bool active() const { return active_ == nullptr || active_->load(); }
  void CountDelivered() { ++received_; }
  void CountDroppedInactive() { ++dropped_inactive_; }

 private:
  class Listener;
  Context* context_;
  std::string topic_name_;
  std::string qos_profile_;
  const std::atomic<bool>* active_;
  std::unique_ptr<Listener> listener_;
  eprosima::fastdds::dds::Topic* topic_ = nullptr;
  eprosima::fastdds::dds::DataReader* reader_ = nullptr;
  std::unique_ptr<LinkEmulator> link_;
  uint64_t received_ = 0;
  uint64_t dropped_inactive_ = 0;
  Rejections rejections_;
};

template <class T>
class Subscription final : public SubscriptionBase {
 public:
  using Callback = std::function<void(const T&, const MessageInfo&)>;
  Subscription(Context& context, const std::string& topic_name, const std::string& qos_profile,
               const std::atomic<bool>* active, Callback callback)
      : SubscriptionBase(context, topic_name, new typename msgs::PubSubTypeOf<T>::type(),
                         qos_profile, active),
        callback_(std::move(callback)) {}

  bool TakeAndDispatch() override {
    // Samples the WiFi emulation delayed, once due, before anything newer.
    if (!held_.empty() && held_.begin()->first <= NowNs()) {
      auto node = held_.extract(held_.begin());
      Dispatch(node.mapped().first, node.mapped().second);
      return true;
    }
    MessageInfo info;
    int64_t due_ns = 0;
    switch (TakeRaw(&sample_, &info, &due_ns)) {
      case Take::kNone:
        return false;
      case Take::kNoData:
      case Take::kLost:
        return true;
      case Take::kData:
        break;
    }
    if (due_ns > NowNs()) {
      held_.emplace(due_ns, std::make_pair(sample_, info));  // equal times keep arrival order
      return true;
    }
    Dispatch(sample_, info);
    return true;
  }
  std::optional<int64_t> NextDueNs() const override {
    if (held_.empty()) return std::nullopt;
    return held_.begin()->first;
  }

 private:
  void Dispatch(const T& sample, const MessageInfo& info) {
    if (!active()) {
      CountDroppedInactive();
      return;
    }
    CountDelivered();
    callback_(sample, info);
  }
  T sample_;  // reused: large messages (images) keep their buffer between samples
  Callback callback_;
  std::multimap<int64_t, std::pair<T, MessageInfo>> held_;  // delayed by the WiFi emulation
};

class Timer final : public EntityBase {
 public:
  Timer(Executor& executor, std::shared_ptr<TimerState> state)
      : executor_(&executor), state_(std::move(state)) {}
  ~Timer() override { Destroy(); }
  void Destroy() override;
  int64_t period_ns() const { return state_->period_ns; }
  uint64_t fired() const { return state_->fired; }
  uint64_t skipped() const { return state_->skipped; }

 private:
  Executor* executor_;
  std::shared_ptr<TimerState> state_;
};

}  // namespace magpie::runtime
