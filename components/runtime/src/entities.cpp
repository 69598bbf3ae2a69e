#include "magpie/runtime/entities.hpp"

#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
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
#include <iterator>
#include <stdexcept>

#include "magpie/runtime/context.hpp"
#include "magpie/runtime/guarded_type.hpp"
#include "magpie/runtime/link_emulation.hpp"

namespace magpie::runtime {
namespace dds = eprosima::fastdds::dds;

namespace {
int64_t ToNs(const eprosima::fastrtps::rtps::Time_t& t) {
  return static_cast<int64_t>(t.seconds()) * kNsPerS + static_cast<int64_t>(t.nanosec());
}
}  // namespace

// --- Publisher -------------------------------------------------------------------------------

PublisherBase::PublisherBase(Context& context, const std::string& topic_name,
                             dds::TopicDataType* type, const std::string& qos_profile,
                             const std::atomic<bool>* active)
    : context_(&context), topic_name_(topic_name), qos_profile_(qos_profile), active_(active) {
  topic_ = context.AcquireTopic(topic_name, type);
  dds::DataWriterQos qos;
  if (context.dds_publisher()->get_datawriter_qos_from_profile(qos_profile, qos) !=
      ReturnCode_t::RETCODE_OK) {
    context.ReleaseTopic(topic_);
    throw std::runtime_error(context.options().qos_file + ": no data_writer profile '" +
                             qos_profile + "' (for " + topic_name + ")");
  }
  writer_ = context.dds_publisher()->create_datawriter(topic_, qos);
  if (writer_ == nullptr) {
    context.ReleaseTopic(topic_);
    throw std::runtime_error("cannot create a writer on " + topic_name + " with profile '" +
                             qos_profile + "'");
  }
}

PublisherBase::~PublisherBase() { Destroy(); }

void PublisherBase::Destroy() {
  if (writer_ == nullptr) return;
  context_->dds_publisher()->delete_datawriter(writer_);
  writer_ = nullptr;
  context_->ReleaseTopic(topic_);
  topic_ = nullptr;
}

int PublisherBase::matched_readers() const {
  if (writer_ == nullptr) return 0;
  dds::PublicationMatchedStatus status;
  writer_->get_publication_matched_status(status);
  return status.current_count;
}

bool PublisherBase::WriteRaw(const void* sample) {
  if (writer_ == nullptr || (active_ != nullptr && !active_->load())) {
    ++dropped_;
    return false;
  }
  // DataWriter::write takes a non-const pointer but does not modify the sample.
  if (!writer_->write(const_cast<void*>(sample))) {
    ++dropped_;
    return false;
  }
  ++published_;
  return true;
}

// --- Subscription ----------------------------------------------------------------------------

class SubscriptionBase::Listener final : public dds::DataReaderListener {
 public:
  Listener(SubscriptionBase* owner, Executor* executor) : owner_(owner), executor_(executor) {}
  void on_data_available(dds::DataReader*) override {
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
    : context_(&context),
      topic_name_(topic_name),
      qos_profile_(qos_profile),
      active_(active),
      listener_(std::make_unique<Listener>(this, &context.executor())) {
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
  // Samples may already be waiting (transient-local durability).
  ready.store(true);
  context.executor().AddWaitable(this);
}

SubscriptionBase::~SubscriptionBase() { Destroy(); }

void SubscriptionBase::Destroy() {
  if (reader_ == nullptr) return;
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
  if (rc != ReturnCode_t::RETCODE_OK) return Take::kNone;
  if (!sample_info.valid_data) return Take::kNoData;
  info->source_timestamp_ns = ToNs(sample_info.source_timestamp);
  info->reception_timestamp_ns = ToNs(sample_info.reception_timestamp);
  const auto& prefix = sample_info.sample_identity.writer_guid().guidPrefix.value;
  std::copy(std::begin(prefix), std::end(prefix), info->writer_prefix.begin());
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
