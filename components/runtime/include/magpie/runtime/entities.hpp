// Typed publishers, subscriptions and timers. The templates are thin: all DDS work happens in the
// non-template bases (entities.cpp), so components do not compile Fast DDS's heavy headers.
//
// Intra-container delivery (ContextOptions::intra_process, on by default; docs/architecture.md):
// a publisher hands each sample to the subscriptions of its own container (context) that DDS
// matched with it as a shared, read-only object, without serialisation; it writes to DDS only
// while a reader elsewhere is matched (another container, a tool) or when its durability keeps a
// history for late joiners (transient local). Subscriptions take samples from both paths in the
// order they arrived, drop the DDS copy of a sample they already had directly, and bound what
// waits by their history depth per instance, as the DDS reader would.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <typeinfo>
#include <utility>
#include <vector>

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

class SubscriptionBase;

// What a publication tap gets (PublicationTap): a published sample, shared and never mutated,
// with the registered type that serialises it.
struct TapSample {
  const std::string* topic = nullptr;   // DDS topic name
  std::shared_ptr<const void> sample;   // the sample itself: no copy was made for the tap
  // The topic's registered type: serialize() and getSerializedSizeProvider() may be called on
  // any thread (shared: it outlives the publisher and the participant while the tap holds it).
  std::shared_ptr<eprosima::fastdds::dds::TopicDataType> type;
  eprosima::fastdds::dds::DataWriter* writer = nullptr;  // valid during Take() only (its QoS)
  std::array<uint8_t, 16> writer_guid{};
  int64_t source_timestamp_ns = 0;      // wall clock when published
};

// Sees every sample the publishers of a context publish on the volatile topics it wants, as a
// subscription of the container would, without DDS and without a copy: the recorder component's
// zero-copy path (docs/recording.md). Registered with Context::AddTap. Both calls run on the
// publishing thread holding the container's intra-delivery lock: they must be quick (O(1), no
// I/O) and must not call back into any context.
class PublicationTap {
 public:
  virtual ~PublicationTap() = default;
  // Whether the tap takes what a publisher of `writer_agent`'s context publishes on `topic`
  // (asked again whenever publishers re-route: keep the answer the same for the same input).
  virtual bool Wants(const std::string& topic, const std::string& writer_agent) = 0;
  virtual void Take(const TapSample& sample) = 0;
};

// A sample handed over inside a container: shared, never mutated after publication.
struct IntraSample {
  std::shared_ptr<const void> sample;
  MessageInfo info;
  uint64_t ticket = 0;                    // arrival order in the container (Context::NextTicket)
  std::array<uint8_t, 16> instance{};     // key hash (keyed types), for the keep-last bound
};

// Samples a publisher lends: its buffers (an image's pixels) are reused from one publication to
// the next instead of reallocated. Filled in place, then handed to Publisher::Publish.
template <class T>
class SamplePool : public std::enable_shared_from_this<SamplePool<T>> {
 public:
  using Loaned = std::unique_ptr<T, std::function<void(T*)>>;
  Loaned Take() {
    std::unique_ptr<T> s;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!free_.empty()) {
        s = std::move(free_.back());
        free_.pop_back();
      }
    }
    if (!s) s = std::make_unique<T>();
    return Loaned(s.release(), Returner());
  }
  // A deleter that gives the sample back (kept at most kMaxFree) or frees it if the pool is gone.
  std::function<void(T*)> Returner() {
    std::weak_ptr<SamplePool> weak = this->shared_from_this();
    return [weak](T* p) {
      if (auto pool = weak.lock()) {
        std::lock_guard<std::mutex> lock(pool->mutex_);
        if (pool->free_.size() < kMaxFree) {
          pool->free_.emplace_back(p);
          return;
        }
      }
      delete p;
    };
  }

 private:
  static constexpr size_t kMaxFree = 4;
  std::mutex mutex_;
  std::vector<std::unique_ptr<T>> free_;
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
  // Samples not sent: the owner was not active, the writer was destroyed, write() failed, or
  // a null sample was given.
  uint64_t dropped() const { return dropped_; }
  // Readers currently matched (local and remote).
  int matched_readers() const;
  eprosima::fastdds::dds::DataWriter* writer() { return writer_; }
  // Samples handed directly to subscriptions of this container (one per subscription), and
  // publications that needed no DDS write (no reader outside the container).
  uint64_t intra_delivered() const { return intra_delivered_; }
  uint64_t dds_skipped() const { return dds_skipped_; }

 protected:
  PublisherBase(Context& context, const std::string& topic_name,
                eprosima::fastdds::dds::TopicDataType* type, const std::string& qos_profile,
                const std::atomic<bool>* active, const std::type_info& cpp_type);
  // Where the next sample goes: false (counted as dropped) if nowhere (inactive, destroyed).
  // Holds the container's intra-delivery lock until Finish().
  bool Begin();
  // True if some subscription or tap of this container takes the sample directly (then share
  // it).
  bool HasLocal() const { return !route_local_.empty() || !route_taps_.empty(); }
  // Hands `shared` (the sample, or null when HasLocal() is false) to the local subscriptions,
  // releases the lock, then writes `sample` to DDS if a reader outside the container needs it.
  // Returns false if the DDS write failed (counted as dropped; the local ones have it).
  bool Finish(const void* sample, std::shared_ptr<const void> shared);
  // A sample that cannot be sent (a null pointer): counted as dropped.
  bool Drop() {
    ++dropped_;
    return false;
  }

 private:
  class Listener;
  void Reroute();
  Context* context_;
  std::string topic_name_;
  std::string qos_profile_;
  const std::atomic<bool>* active_;
  const std::type_info* cpp_type_ = nullptr;  // intra delivery only to subscriptions of this type
  eprosima::fastdds::dds::Topic* topic_ = nullptr;
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
  std::array<uint8_t, 16> writer_guid_{};  // writer_'s GUID (its participant's prefix first)
  eprosima::fastdds::dds::TopicDataType* type_ = nullptr;  // registered (for keys)
  std::shared_ptr<eprosima::fastdds::dds::TopicDataType> type_holder_;  // keeps it for taps
  std::unique_ptr<Listener> listener_;
  bool transient_local_ = false;
  bool keyed_ = false;
  std::vector<SubscriptionBase*> route_local_;
  std::vector<PublicationTap*> route_taps_;
  bool route_remote_ = true;
  uint64_t matched_version_seen_ = ~0ull;   // the writer's matching when the route was made
  uint64_t registry_version_seen_ = ~0ull;  // the container's subscriptions then
  std::unique_lock<std::mutex> intra_lock_;
  uint64_t dds_writes_ = 0;
  uint64_t published_ = 0;
  uint64_t dropped_ = 0;
  uint64_t intra_delivered_ = 0;
  uint64_t dds_skipped_ = 0;
};

template <class T>
class Publisher final : public PublisherBase {
 public:
  using Loaned = typename SamplePool<T>::Loaned;
  Publisher(Context& context, const std::string& topic_name, const std::string& qos_profile,
            const std::atomic<bool>* active)
      : PublisherBase(context, topic_name, new typename msgs::PubSubTypeOf<T>::type(), qos_profile,
                      active, typeid(T)),
        pool_(std::make_shared<SamplePool<T>>()) {}
  // Returns false (counted in dropped()) if the sample was not sent. Subscriptions of this
  // container get one shared copy of it.
  bool Publish(const T& message) {
    if (!Begin()) return false;
    return Finish(&message, HasLocal() ? std::make_shared<const T>(message) : nullptr);
  }
  // The same without a copy: the sample itself is shared with the subscriptions of this
  // container (and must not be touched afterwards: it is theirs).
  bool Publish(std::unique_ptr<T> message) {
    if (!message) return Drop();
    if (!Begin()) return false;
    std::shared_ptr<const T> shared(std::move(message));
    return Finish(shared.get(), HasLocal() ? shared : nullptr);
  }
  // A sample to fill in place (buffers kept from an earlier loan), then Publish(std::move(it)).
  Loaned Loan() { return pool_->Take(); }
  bool Publish(Loaned message) {
    if (!message) return Drop();
    if (!Begin()) return false;
    std::shared_ptr<const T> shared(message.release(), pool_->Returner());
    return Finish(shared.get(), HasLocal() ? shared : nullptr);
  }

 private:
  std::shared_ptr<SamplePool<T>> pool_;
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
  // Samples received directly from publishers of this container; keep-last drops among them;
  // DDS copies of samples already received directly (discarded).
  uint64_t intra_received() const { return intra_received_; }
  uint64_t intra_dropped() const { return intra_dropped_; }
  uint64_t dds_duplicates() const { return dds_duplicates_; }

  // For publishers of the same container (entities.cpp).
  const std::type_info& cpp_type() const { return *cpp_type_; }
  const std::array<uint8_t, 16>& reader_guid() const { return reader_guid_; }
  // From writer `writer_guid`'s DDS sequence number `from_seq` on, its samples come directly.
  void AddIntraWriter(const std::array<uint8_t, 16>& writer_guid, uint64_t from_seq);
  // Queues a sample handed over directly (keep-last: the oldest of its instance goes when the
  // history depth is reached) and wakes the executor.
  void EnqueueIntra(IntraSample sample);

 protected:
  SubscriptionBase(Context& context, const std::string& topic_name,
                   eprosima::fastdds::dds::TopicDataType* type, const std::string& qos_profile,
                   const std::atomic<bool>* active, const std::type_info& cpp_type);
  // The next directly handed sample if it arrived before anything DDS holds for this reader.
  bool PopIntra(IntraSample* out);
  // A DDS notification (listener thread): its arrival ticket, to keep both paths in order.
  void NoteDdsArrival();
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
  const std::type_info* cpp_type_ = nullptr;
  std::array<uint8_t, 16> reader_guid_{};
  std::atomic<bool> registered_{false};  // in the intra-delivery registry (read by DDS threads)
  size_t depth_ = 1;         // history depth per instance (keep last), or the sample limit
  // Guarded by intra_mutex_: filled by publishers (any thread), drained by the executor.
  std::mutex intra_mutex_;
  std::deque<IntraSample> intra_;
  std::deque<uint64_t> dds_tickets_;  // arrival tickets of DDS notifications not yet taken
  std::vector<std::pair<std::array<uint8_t, 16>, uint64_t>> intra_writers_;
  uint64_t intra_received_ = 0;
  uint64_t intra_dropped_ = 0;
  uint64_t dds_duplicates_ = 0;
};

template <class T>
class Subscription final : public SubscriptionBase {
 public:
  using Callback = std::function<void(const T&, const MessageInfo&)>;
  Subscription(Context& context, const std::string& topic_name, const std::string& qos_profile,
               const std::atomic<bool>* active, Callback callback)
      : SubscriptionBase(context, topic_name, new typename msgs::PubSubTypeOf<T>::type(),
                         qos_profile, active, typeid(T)),
        callback_(std::move(callback)) {}

  bool TakeAndDispatch() override {
    // Samples the WiFi emulation delayed, once due, before anything newer.
    if (!held_.empty() && held_.begin()->first <= NowNs()) {
      auto node = held_.extract(held_.begin());
      Dispatch(node.mapped().first, node.mapped().second);
      return true;
    }
    // Samples from this container, in arrival order with those DDS holds.
    IntraSample direct;
    if (PopIntra(&direct)) {
      Dispatch(*static_cast<const T*>(direct.sample.get()), direct.info);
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
