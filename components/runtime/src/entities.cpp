#include "magpie/runtime/entities.hpp"

#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/core/status/SubscriptionMatchedStatus.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <iterator>
#include <stdexcept>

#include "magpie/runtime/context.hpp"
#include "magpie/runtime/guarded_type.hpp"
#include "magpie/runtime/guid.hpp"
#include "magpie/runtime/link_emulation.hpp"

namespace magpie::runtime {
namespace dds = eprosima::fastdds::dds;

namespace {
int64_t ToNs(const eprosima::fastrtps::rtps::Time_t& t) {
  return static_cast<int64_t>(t.seconds()) * kNsPerS + static_cast<int64_t>(t.nanosec());
}

std::array<uint8_t, 16> HandleBytes(const eprosima::fastrtps::rtps::InstanceHandle_t& h) {
  std::array<uint8_t, 16> b{};
  const eprosima::fastrtps::rtps::octet* v = h.value;
  std::copy(v, v + b.size(), b.begin());
  return b;
}

int64_t WallNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}
}  // namespace

// The readers DDS matched with a writer (runs on DDS threads): the route of intra delivery
// follows DDS's matching, so QoS compatibility and permissions decide as they do on the wire.
// Fast DDS calls this once per match or unmatch, with that reader's handle. The status's
// current_count_change is not used: any get_publication_matched_status() on another thread
// (matched_readers(), the mission runner's matching wait) resets it, so a match could read as
// no change. The absolute current_count is never reset: it says which way this event went.
class PublisherBase::Listener final : public dds::DataWriterListener {
 public:
  void on_publication_matched(dds::DataWriter*, const dds::PublicationMatchedStatus& status) override {
    std::lock_guard<std::mutex> lock(mutex);
    const auto reader = HandleBytes(status.last_subscription_handle);
    const auto it = std::find(matched.begin(), matched.end(), reader);
    const int delta = status.current_count - last_count;
    last_count = status.current_count;
    const bool add = delta > 0 || (delta == 0 && it == matched.end());
    if (add && it == matched.end()) {
      matched.push_back(reader);
    } else if (!add && it != matched.end()) {
      matched.erase(it);
    }
    version.fetch_add(1);
  }
  std::mutex mutex;
  std::vector<std::array<uint8_t, 16>> matched;
  int last_count = 0;
  std::atomic<uint64_t> version{0};
};

// --- Publisher -------------------------------------------------------------------------------

PublisherBase::PublisherBase(Context& context, const std::string& topic_name,
                             dds::TopicDataType* type, const std::string& qos_profile,
                             const std::atomic<bool>* active)
    : PublisherBase(context, topic_name, type, qos_profile, active, typeid(void)) {}

PublisherBase::PublisherBase(Context& context, const std::string& topic_name,
                             dds::TopicDataType* type, const std::string& qos_profile,
                             const std::atomic<bool>* active, const std::type_info& cpp_type)
    : context_(&context),
      topic_name_(topic_name),
      qos_profile_(qos_profile),
      active_(active),
      cpp_type_(&cpp_type),
      listener_(std::make_unique<Listener>()) {
  topic_ = context.AcquireTopic(topic_name, type);
  dds::DataWriterQos qos;
  if (context.dds_publisher()->get_datawriter_qos_from_profile(qos_profile, qos) !=
      ReturnCode_t::RETCODE_OK) {
    context.ReleaseTopic(topic_);
    throw std::runtime_error(context.options().qos_file + ": no data_writer profile '" +
                             qos_profile + "' (for " + topic_name + ")");
  }
  transient_local_ = qos.durability().kind != dds::VOLATILE_DURABILITY_QOS;
  writer_ = context.dds_publisher()->create_datawriter(topic_, qos, listener_.get(),
                                                       dds::StatusMask::publication_matched());
  if (writer_ == nullptr) {
    context.ReleaseTopic(topic_);
    throw std::runtime_error("cannot create a writer on " + topic_name + " with profile '" +
                             qos_profile + "'");
  }
  writer_guid_ = GuidBytes(writer_->guid());
  type_holder_ = context.participant()->find_type(topic_->get_type_name());
  type_ = type_holder_.get();
  keyed_ = type_ != nullptr && type_->m_isGetKeyDefined;
}

PublisherBase::~PublisherBase() { Destroy(); }

void PublisherBase::Destroy() {
  if (writer_ == nullptr) return;
  writer_->set_listener(nullptr);
  context_->dds_publisher()->delete_datawriter(writer_);
  writer_ = nullptr;
  context_->ReleaseTopic(topic_);
  topic_ = nullptr;
  route_local_.clear();
  route_taps_.clear();
}

int PublisherBase::matched_readers() const {
  if (writer_ == nullptr) return 0;
  dds::PublicationMatchedStatus status;
  writer_->get_publication_matched_status(status);
  return status.current_count;
}

// The subscriptions of this context DDS matched with the writer, and whether any matched reader
// is elsewhere. Called holding the context's intra mutex.
void PublisherBase::Reroute() {
  const uint64_t matched_version = listener_->version.load();
  const uint64_t registry_version = context_->intra_version();
  if (matched_version == matched_version_seen_ && registry_version == registry_version_seen_) return;
  matched_version_seen_ = matched_version;
  registry_version_seen_ = registry_version;
  std::vector<std::array<uint8_t, 16>> matched;
  size_t matched_count = 0;
  {
    std::lock_guard<std::mutex> lock(listener_->mutex);
    matched = listener_->matched;
    matched_count = static_cast<size_t>(std::max(0, listener_->last_count));
  }
  route_local_.clear();
  std::vector<SubscriptionBase*> subs;
  context_->IntraSubscriptions(topic_name_, &subs);
  if (*cpp_type_ != typeid(void)) {
    for (SubscriptionBase* sub : subs) {
      if (sub->cpp_type() != *cpp_type_) continue;
      if (std::find(matched.begin(), matched.end(), sub->reader_guid()) == matched.end()) continue;
      route_local_.push_back(sub);
      // DDS copies of what it gets directly from here on are duplicates.
      sub->AddIntraWriter(writer_guid_, dds_writes_ + 1);
    }
  }
  // Taps see volatile topics only: a transient-local history is written to DDS anyway, and a
  // tap registered late would miss what was published before it.
  route_taps_.clear();
  if (!transient_local_ && type_ != nullptr) {
    std::vector<PublicationTap*> taps;
    context_->IntraTaps(&taps);
    for (PublicationTap* tap : taps) {
      if (tap->Wants(topic_name_, context_->agent_id())) route_taps_.push_back(tap);
    }
  }
  // DDS's count decides whether anyone is elsewhere: were a handle ever missed, the reader it
  // belongs to still gets the DDS copy.
  route_remote_ = std::max(matched.size(), matched_count) > route_local_.size();
}

bool PublisherBase::Begin() {
  if (writer_ == nullptr || (active_ != nullptr && !active_->load())) {
    ++dropped_;
    return false;
  }
  if (context_->options().intra_process) {
    intra_lock_ = std::unique_lock<std::mutex>(context_->intra_mutex());
    Reroute();
  } else {
    route_local_.clear();
    route_taps_.clear();
    route_remote_ = true;
  }
  return true;
}

bool PublisherBase::Finish(const void* sample, std::shared_ptr<const void> shared) {
  const int64_t now_ns = shared && HasLocal() ? WallNs() : 0;  // one stamp for both paths
  if (!route_local_.empty() && shared) {
    IntraSample s;
    s.sample = shared;  // taps below may share it too
    s.info.source_timestamp_ns = now_ns;
    s.info.reception_timestamp_ns = now_ns;
    std::copy(writer_guid_.begin(), writer_guid_.begin() + 12, s.info.writer_prefix.begin());
    if (keyed_) {
      eprosima::fastrtps::rtps::InstanceHandle_t handle;
      if (type_->getKey(const_cast<void*>(sample), &handle, false)) s.instance = HandleBytes(handle);
    }
    for (size_t i = 0; i < route_local_.size(); ++i) {
      IntraSample copy = s;  // shares the sample
      copy.ticket = context_->NextTicket();
      route_local_[i]->EnqueueIntra(std::move(copy));
      ++intra_delivered_;
    }
  }
  if (!route_taps_.empty() && shared) {
    TapSample t;
    t.topic = &topic_name_;
    t.sample = std::move(shared);
    t.type = type_holder_;
    t.writer = writer_;
    t.writer_guid = writer_guid_;
    t.source_timestamp_ns = now_ns;
    for (PublicationTap* tap : route_taps_) tap->Take(t);
  }
  if (intra_lock_.owns_lock()) intra_lock_.unlock();
  // DDS: for readers elsewhere, and for late joiners when the writer keeps a history.
  if (!route_remote_ && !transient_local_) {
    ++dds_skipped_;
    ++published_;
    return true;
  }
  // DataWriter::write takes a non-const pointer but does not modify the sample.
  if (!writer_->write(const_cast<void*>(sample))) {
    ++dropped_;
    return false;
  }
  ++dds_writes_;
  ++published_;
  return true;
}

// --- Subscription ----------------------------------------------------------------------------

class SubscriptionBase::Listener final : public dds::DataReaderListener {
 public:
  Listener(SubscriptionBase* owner, Executor* executor) : owner_(owner), executor_(executor) {}
  void on_data_available(dds::DataReader*) override {
    owner_->NoteDdsArrival();
    // Wall clock and the executor parked: run the callback here (one wake-up less); else mark
    // ready and wake the executor thread.
    if (executor_->TryDispatchInline(owner_)) return;
    owner_->ready.store(true);
    executor_->Notify();
  }

 private:
  SubscriptionBase* owner_;
  Executor* executor_;
};

SubscriptionBase::SubscriptionBase(Context& context, const std::string& topic_name,
                                   dds::TopicDataType* type, const std::string& qos_profile,
                                   const std::atomic<bool>* active)
    : SubscriptionBase(context, topic_name, type, qos_profile, active, typeid(void)) {}

SubscriptionBase::SubscriptionBase(Context& context, const std::string& topic_name,
                                   dds::TopicDataType* type, const std::string& qos_profile,
                                   const std::atomic<bool>* active, const std::type_info& cpp_type)
    : context_(&context),
      topic_name_(topic_name),
      qos_profile_(qos_profile),
      active_(active),
      listener_(std::make_unique<Listener>(this, &context.executor())),
      cpp_type_(&cpp_type) {
  topic_ = context.AcquireTopic(topic_name, type);
  dds::DataReaderQos qos;
  if (context.dds_subscriber()->get_datareader_qos_from_profile(qos_profile, qos) !=
      ReturnCode_t::RETCODE_OK) {
    context.ReleaseTopic(topic_);
    throw std::runtime_error(context.options().qos_file + ": no data_reader profile '" +
                             qos_profile + "' (for " + topic_name + ")");
  }
  reader_ = context.dds_subscriber()->create_datareader(topic_, qos, listener_.get(),
                                                       dds::StatusMask::data_available());
  if (reader_ == nullptr) {
    context.ReleaseTopic(topic_);
    throw std::runtime_error("cannot create a reader on " + topic_name + " with profile '" +
                             qos_profile + "'");
  }
  const LinkEmulationOptions& link = context.options().link;
  if (LinkEmulator::Applies(link, topic_name)) {
    link_ = std::make_unique<LinkEmulator>(
        link, context.agent_id(), topic_name,
        qos.reliability().kind == dds::RELIABLE_RELIABILITY_QOS, context.start_ns());
  }
  depth_ = qos.history().kind == dds::KEEP_LAST_HISTORY_QOS
               ? static_cast<size_t>(std::max<int32_t>(1, qos.history().depth))
               : static_cast<size_t>(std::max<int32_t>(1, qos.resource_limits().max_samples));
  reader_guid_ = GuidBytes(reader_->guid());
  if (context.options().intra_process && cpp_type != typeid(void)) {
    // A topic under the WiFi emulation takes only its own container's samples directly.
    context.RegisterIntra(topic_name, this, link_ == nullptr);
    registered_ = true;
  }
  // Samples may already be waiting (transient-local durability).
  ready.store(true);
  context.executor().AddWaitable(this);
}

SubscriptionBase::~SubscriptionBase() { Destroy(); }

void SubscriptionBase::AddIntraWriter(const std::array<uint8_t, 16>& writer_guid, uint64_t from_seq) {
  std::lock_guard<std::mutex> lock(intra_mutex_);
  for (const auto& w : intra_writers_) {
    if (w.first == writer_guid) return;
  }
  intra_writers_.emplace_back(writer_guid, from_seq);
}

void SubscriptionBase::EnqueueIntra(IntraSample sample) {
  {
    std::lock_guard<std::mutex> lock(intra_mutex_);
    // Keep last per instance, as the DDS reader's history would.
    size_t same = 0;
    for (const auto& s : intra_) same += s.instance == sample.instance ? 1 : 0;
    if (same >= depth_) {
      for (auto it = intra_.begin(); it != intra_.end(); ++it) {
        if (it->instance == sample.instance) {
          intra_.erase(it);
          ++intra_dropped_;
          break;
        }
      }
    }
    intra_.push_back(std::move(sample));
  }
  ready.store(true);
  context_->executor().Notify();
}

void SubscriptionBase::NoteDdsArrival() {
  if (!registered_) return;
  const uint64_t ticket = context_->NextTicket();
  std::lock_guard<std::mutex> lock(intra_mutex_);
  dds_tickets_.push_back(ticket);
}

bool SubscriptionBase::PopIntra(IntraSample* out) {
  std::lock_guard<std::mutex> lock(intra_mutex_);
  if (intra_.empty()) return false;
  if (!dds_tickets_.empty() && dds_tickets_.front() < intra_.front().ticket) return false;
  *out = std::move(intra_.front());
  intra_.pop_front();
  ++intra_received_;
  return true;
}

void SubscriptionBase::Destroy() {
  if (reader_ == nullptr) return;
  if (registered_) {
    context_->UnregisterIntra(topic_name_, this);
    registered_ = false;
  }
  context_->executor().RemoveWaitable(this);
  reader_->set_listener(nullptr);
  context_->dds_subscriber()->delete_datareader(reader_);
  reader_ = nullptr;
  context_->ReleaseTopic(topic_);
  topic_ = nullptr;
}

int SubscriptionBase::matched_writers() const {
  if (reader_ == nullptr) return 0;
  dds::SubscriptionMatchedStatus status;
  reader_->get_subscription_matched_status(status);
  return status.current_count;
}

int64_t SubscriptionBase::NowNs() const { return context_->clock().NowNs(); }

SubscriptionBase::Take SubscriptionBase::TakeRaw(void* sample, MessageInfo* info,
                                                 int64_t* due_ns) {
  if (reader_ == nullptr) return Take::kNone;
  dds::SampleInfo sample_info;
  const uint64_t rejected_before = rejections_.malformed;
  ReturnCode_t rc;
  {
    // Samples that fail their type's check are dropped inside take (GuardedType), counted here.
    RejectionScope scope(&rejections_);
    rc = reader_->take_next_sample(sample, &sample_info);
  }
  if (rejections_.malformed != rejected_before) {
    context_->CountRejected(topic_name_, rejections_.malformed - rejected_before, rejections_.last_reason);
  }
  if (registered_) {
    std::lock_guard<std::mutex> lock(intra_mutex_);
    if (rc != ReturnCode_t::RETCODE_OK) {
      // Nothing left: notifications still queued were for samples already gone (a range
      // notified at once, or replaced in the history). What came directly is next.
      dds_tickets_.clear();
      return intra_.empty() ? Take::kNone : Take::kNoData;
    }
    if (!dds_tickets_.empty()) dds_tickets_.pop_front();
    // The DDS copy of a sample this reader had directly.
    const auto writer = GuidBytes(sample_info.sample_identity.writer_guid());
    for (const auto& w : intra_writers_) {
      if (w.first == writer && sample_info.sample_identity.sequence_number().to64long() >= w.second) {
        ++dds_duplicates_;
        return Take::kNoData;
      }
    }
  }
  if (rc != ReturnCode_t::RETCODE_OK) return Take::kNone;
  if (!sample_info.valid_data) return Take::kNoData;
  info->source_timestamp_ns = ToNs(sample_info.source_timestamp);
  info->reception_timestamp_ns = ToNs(sample_info.reception_timestamp);
  info->writer_prefix = PrefixBytes(sample_info.sample_identity.writer_guid().guidPrefix);
  const int64_t now = NowNs();
  *due_ns = now;
  if (link_) {
    const auto& guid = sample_info.sample_identity.writer_guid();
    uint64_t key = 14695981039346656037ull;  // FNV-1a of the writer's GUID: one queue per writer
    for (auto b : guid.guidPrefix.value) key = (key ^ b) * 1099511628211ull;
    for (auto b : guid.entityId.value) key = (key ^ b) * 1099511628211ull;
    const LinkStats before = link_->stats();
    const LinkEmulator::Verdict v =
        link_->OnSample(now, context_->ParticipantName(guid.guidPrefix), key,
                        sample_info.sample_identity.sequence_number().to64long());
    const LinkStats& after = link_->stats();
    context_->AddLinkStats({after.samples - before.samples, after.lost - before.lost,
                            after.retried - before.retried, after.delayed - before.delayed});
    if (!v.deliver) return Take::kLost;
    *due_ns = v.due_ns;
  }
  return Take::kData;
}

// --- Timer -----------------------------------------------------------------------------------

void Timer::Destroy() {
  if (state_->cancelled) return;
  executor_->RemoveTimer(state_);
}

}  // namespace magpie::runtime
