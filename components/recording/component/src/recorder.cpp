#include "magpie/recording/recorder.hpp"

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/core/status/SubscriptionMatchedStatus.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/rtps/common/SerializedPayload.h>

#include <chrono>
#include <condition_variable>
#include <cstring>
#include <ctime>
#include <deque>
#include <set>
#include <thread>

#include "magpie/msgs/schemas.hpp"
#include "magpie/msgs/type_registry.hpp"
#include "magpie/recording/record_writer.hpp"
#include "magpie/runtime/context.hpp"
#include "magpie/runtime/guid.hpp"
#include "magpie/runtime/qos.hpp"
#include "magpie/recording/raw_type.hpp"

namespace magpie::recording {
namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;

namespace {

uint64_t WallNs() {
  return static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                   std::chrono::system_clock::now().time_since_epoch())
                                   .count());
}

double Seconds(const eprosima::fastrtps::Duration_t& d) {
  if (d == eprosima::fastrtps::c_TimeInfinite) return -1.0;
  return static_cast<double>(d.seconds) + 1e-9 * d.nanosec;
}

using Guid = std::array<uint8_t, 16>;
using runtime::GuidBytes;

// The rosbag2 QoS fields of a discovered writer (WriterQos) or of a local one (DataWriterQos).
using Duration = eprosima::fastrtps::Duration_t;
OfferedQos ToOfferedQos(fdds::ReliabilityQosPolicyKind reliability,
                        fdds::DurabilityQosPolicyKind durability, const Duration& deadline,
                        const Duration& lifespan, fdds::LivelinessQosPolicyKind liveliness,
                        const Duration& lease) {
  OfferedQos q;
  q.reliable = reliability == fdds::RELIABLE_RELIABILITY_QOS;
  q.transient_local = durability != fdds::VOLATILE_DURABILITY_QOS;
  q.deadline_s = Seconds(deadline);
  q.lifespan_s = Seconds(lifespan);
  q.manual_by_topic = liveliness == fdds::MANUAL_BY_TOPIC_LIVELINESS_QOS;
  q.lease_s = Seconds(lease);
  return q;
}

struct Discovered {
  std::string topic, type;
  bool keyed = false;
  Guid guid{};
  OfferedQos qos;
};

// A sample taken from a publisher of the container: the published object, serialised by its
// registered type when the writer thread writes it.
class TappedPayload final : public DeferredPayload {
 public:
  TappedPayload(std::shared_ptr<const void> sample, std::shared_ptr<fdds::TopicDataType> type)
      : sample_(std::move(sample)), type_(std::move(type)) {
    size_ = type_->getSerializedSizeProvider(const_cast<void*>(sample_.get()))();
  }
  size_t size() const override { return size_; }
  bool Serialize(uint8_t* out, size_t capacity, size_t* length) const override {
    if (capacity < size_) return false;
    // `out` is zeroed (McapWriter::WriteInPlace): the alignment padding CDR leaves unwritten is
    // zero, so the file's bytes depend on the sample only (a replay compares them).
    rtps::SerializedPayload_t payload;
    payload.data = out;  // borrowed: handed back before the payload's destructor frees it
    payload.max_size = static_cast<uint32_t>(capacity);
    // TopicDataType::serialize takes a non-const pointer but does not modify the sample.
    const bool ok = type_->serialize(const_cast<void*>(sample_.get()), &payload);
    *length = payload.length;
    payload.data = nullptr;
    payload.max_size = 0;
    return ok;
  }

 private:
  std::shared_ptr<const void> sample_;
  std::shared_ptr<fdds::TopicDataType> type_;
  size_t size_ = 0;
};

// "rt/mav1/odometry" -> "/mav1/odometry": channels carry ROS 2 names, as rosbag2 writes them.
std::string RosName(const std::string& dds_topic) {
  return dds_topic.compare(0, 3, "rt/") == 0 ? dds_topic.substr(2) : dds_topic;
}

}  // namespace

class Recorder::Impl final : public fdds::DomainParticipantListener {
 public:
  explicit Impl(const RecorderOptions& o) : options(o), queue(o.queue_bytes), tap(this) {
    RecordWriterOptions w;
    w.output = o.output;
    w.compression = o.compression == "lz4"    ? McapWriterOptions::Compression::kLz4
                    : o.compression == "none" ? McapWriterOptions::Compression::kNone
                                              : McapWriterOptions::Compression::kZstd;
    w.crc = o.crc;
    w.chunk_bytes = o.chunk_bytes;
    w.flush_period_s = o.flush_period_s;
    w.split_bytes = o.split_bytes;
    w.split_duration_s = o.split_duration_s;
    writer = std::make_unique<RecordWriter>(&queue, w, [this](const std::string& topic) {
      return Describe(topic);
    });
  }

  struct TopicState;
  class ReaderListener final : public fdds::DataReaderListener {
   public:
    ReaderListener(Impl* impl, TopicState* topic) : impl_(impl), topic_(topic) {}
    void on_data_available(fdds::DataReader* reader) override {
      RawSample raw;
      fdds::SampleInfo info;
      while (reader->take_next_sample(&raw, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        // The tap has it already (a writer of the container on a topic other writers share).
        if (impl_->options.tap_context != nullptr &&
            impl_->TappedWriter(topic_, GuidBytes(info.sample_identity.writer_guid()))) {
          continue;
        }
        RecordedSample s;
        s.topic = topic_->name;
        s.sequence = ++topic_->sequence;
        s.log_time_ns = impl_->LogTimeNs();
        s.publish_time_ns = static_cast<uint64_t>(info.source_timestamp.to_ns());
        s.data = std::move(raw.data);
        s.bulk = topic_->bulk;
        impl_->queue.Push(std::move(s));
      }
    }

   private:
    Impl* impl_;
    TopicState* topic_;
  };

  struct TopicState {
    std::string name, type;
    bool keyed = false, bulk = false;
    std::vector<OfferedQos> writers;  // one per writer (writer_guids), for the channel metadata
    std::set<Guid> writer_guids;
    std::map<Guid, bool> tapped;      // whether the tap takes a writer's samples (DDS skips them)
    bool has_tapped_writer = false;   // some writer's samples come through the tap
    bool reader_requested = false;    // a DDS reader is (being) created
    fdds::Topic* topic = nullptr;
    fdds::DataReader* reader = nullptr;
    std::unique_ptr<ReaderListener> listener;
    std::atomic<uint32_t> sequence{0};
  };

  void on_publisher_discovery(fdds::DomainParticipant*, rtps::WriterDiscoveryInfo&& info) override {
    if (info.status != rtps::WriterDiscoveryInfo::DISCOVERED_WRITER) return;
    const std::string topic = info.info.topicName().to_string();
    if (!filter.Selected(topic)) return;
    Discovered d;
    d.topic = topic;
    d.type = info.info.typeName().to_string();
    d.keyed = info.info.topicKind() == rtps::WITH_KEY;
    d.guid = GuidBytes(info.info.guid());
    const auto& q = info.info.m_qos;
    d.qos = ToOfferedQos(q.m_reliability.kind, q.m_durability.kind, q.m_deadline.period,
                         q.m_lifespan.duration, q.m_liveliness.kind,
                         q.m_liveliness.lease_duration);
    {
      std::lock_guard<std::mutex> lock(mutex);
      writer_transient_local[d.guid] = d.qos.transient_local;
      pending.push_back(std::move(d));
    }
    setup_cv.notify_one();  // entities are created on the setup thread, not in this callback
  }

  // Setup thread: a reader for each newly discovered topic, with the writer's reliability and
  // durability (so a reliable or latched topic is recorded as such). DDS entities are created
  // without holding `mutex`: Fast DDS calls on_publisher_discovery with its own locks held, and
  // that callback takes `mutex`.
  void SetupLoop() {
    std::unique_lock<std::mutex> lock(mutex);
    while (!stopping) {
      setup_cv.wait(lock, [this] { return stopping || !pending.empty(); });
      while (!stopping && !pending.empty()) {
        Discovered d = std::move(pending.front());
        pending.pop_front();
        // Not holding `mutex`: the tap's registry lock is taken before it on publishing threads.
        lock.unlock();
        const bool tapped = Tapped(d.guid, d.topic, d.qos.transient_local);
        lock.lock();
        // In the map before its reader exists: the writer thread looks samples' topics up there.
        TopicState* t = FindOrAddTopicLocked(d.topic, d.type, d.keyed);
        if (t->writer_guids.insert(d.guid).second) t->writers.push_back(d.qos);
        t->tapped[d.guid] = tapped;
        if (tapped) {
          t->has_tapped_writer = true;
          continue;  // its samples come through the tap: no DDS reader for it
        }
        if (t->reader_requested) continue;
        t->reader_requested = true;
        lock.unlock();
        CreateReader(t, d);
        lock.lock();
      }
    }
  }

  void CreateReader(TopicState* t, const Discovered& d) {
    if (participant->find_type(d.type).empty()) {
      fdds::TypeSupport support(new RawType(d.type, d.keyed, msgs::CreateTypeSupport(d.type)));
      if (support.register_type(participant) != ReturnCode_t::RETCODE_OK) return;
    }
    t->topic = participant->create_topic(d.topic, d.type, fdds::TOPIC_QOS_DEFAULT);
    if (t->topic == nullptr) return;
    fdds::DataReaderQos qos = fdds::DATAREADER_QOS_DEFAULT;
    qos.reliability().kind =
        d.qos.reliable ? fdds::RELIABLE_RELIABILITY_QOS : fdds::BEST_EFFORT_RELIABILITY_QOS;
    qos.durability().kind = d.qos.transient_local ? fdds::TRANSIENT_LOCAL_DURABILITY_QOS
                                                  : fdds::VOLATILE_DURABILITY_QOS;
    qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
    qos.history().depth = 100;
    qos.endpoint().history_memory_policy = rtps::DYNAMIC_REUSABLE_MEMORY_MODE;
    t->listener = std::make_unique<ReaderListener>(this, t);
    fdds::DataReader* reader = subscriber->create_datareader(t->topic, qos, t->listener.get(),
                                                             fdds::StatusMask::data_available());
    std::lock_guard<std::mutex> lock(mutex);  // WaitForTopics reads it
    t->reader = reader;
  }

  // Holding `mutex`.
  TopicState* FindOrAddTopicLocked(const std::string& name, const std::string& type, bool keyed) {
    auto it = topics.find(name);
    if (it != topics.end()) return it->second.get();
    auto owned = std::make_unique<TopicState>();
    TopicState* t = owned.get();
    t->name = name;
    t->type = type;
    t->keyed = keyed;
    t->bulk = IsBulkType(type);
    topics[name] = std::move(owned);
    return t;
  }

  // The tap's rule (RecorderOptions::tap_context): a selected topic of the tapped context's own
  // publishers, or one in this agent's namespace from its group.
  bool TapWants(const std::string& topic, const std::string& writer_agent) const {
    if (!filter.Selected(topic) || options.tap_context == nullptr) return false;
    const std::string& agent = options.tap_context->agent_id();
    return writer_agent == agent ||
           (!agent.empty() && topic.compare(0, agent.size() + 4, "rt/" + agent + "/") == 0);
  }

  // Whether the writer `guid`'s samples reach the recorder through the tap (not holding `mutex`).
  bool Tapped(const Guid& guid, const std::string& topic, bool transient_local) const {
    if (options.tap_context == nullptr || transient_local) return false;
    std::array<uint8_t, 12> prefix{};
    std::copy(guid.begin(), guid.begin() + 12, prefix.begin());
    std::string writer_agent;
    return options.tap_context->TapReaches(prefix, options.tap_group, &writer_agent) &&
           TapWants(topic, writer_agent);
  }

  // DDS listener threads: a sample from a writer the tap takes is a duplicate.
  bool TappedWriter(TopicState* t, const Guid& guid) {
    bool transient_local = false;
    {
      std::lock_guard<std::mutex> lock(mutex);
      auto it = t->tapped.find(guid);
      if (it != t->tapped.end()) return it->second;
      auto d = writer_transient_local.find(guid);
      // Not discovered (cannot happen for a matched writer): keep the sample; a duplicate
      // rather than a loss.
      if (d == writer_transient_local.end()) return false;
      transient_local = d->second;
    }
    const bool tapped = Tapped(guid, t->name, transient_local);
    std::lock_guard<std::mutex> lock(mutex);
    t->tapped.emplace(guid, tapped);
    return tapped;
  }

  // The container's publishers call this (PublicationTap::Take), holding its intra lock.
  void TakeTapped(const runtime::TapSample& ts) {
    if (!ts.sample || !ts.type) return;
    RecordedSample s;
    s.topic = *ts.topic;
    TopicState* t = nullptr;
    {
      std::lock_guard<std::mutex> lock(mutex);
      t = FindOrAddTopicLocked(s.topic, ts.type->getName(), ts.type->m_isGetKeyDefined);
      if (t->writer_guids.insert(ts.writer_guid).second) {
        const fdds::DataWriterQos& q = ts.writer->get_qos();
        t->writers.push_back(ToOfferedQos(q.reliability().kind, q.durability().kind,
                                          q.deadline().period, q.lifespan().duration,
                                          q.liveliness().kind, q.liveliness().lease_duration));
      }
      t->tapped[ts.writer_guid] = true;
      t->has_tapped_writer = true;
    }
    s.sequence = ++t->sequence;
    s.log_time_ns = LogTimeNs();
    s.publish_time_ns = static_cast<uint64_t>(std::max<int64_t>(0, ts.source_timestamp_ns));
    s.deferred = std::make_shared<TappedPayload>(ts.sample, ts.type);
    s.bulk = t->bulk;
    tapped_count.fetch_add(1);
    queue.Push(std::move(s));
  }

  class Tap final : public runtime::PublicationTap {
   public:
    explicit Tap(Impl* impl) : impl_(impl) {}
    bool Wants(const std::string& topic, const std::string& writer_agent) override {
      return impl_->TapWants(topic, writer_agent);
    }
    void Take(const runtime::TapSample& sample) override { impl_->TakeTapped(sample); }

   private:
    Impl* impl_;
  };

  // The writer thread's description of a topic: channel name, schema, QoS metadata.
  ChannelDescription Describe(const std::string& topic) {
    ChannelDescription d;
    d.channel_topic = RosName(topic);
    std::string qos_yaml;
    {
      std::lock_guard<std::mutex> lock(mutex);
      auto it = topics.find(topic);
      if (it != topics.end()) {
        d.type = it->second->type;
        qos_yaml = RosbagOfferedQosYaml(it->second->writers);
      }
    }
    if (const msgs::TypeSchema* schema = msgs::FindSchema(d.type)) {
      d.schema_name = schema->name;
      d.schema_encoding = "ros2idl";
      d.schema_data = schema->ros2idl;
    }
    d.metadata = {{"offered_qos_profiles", qos_yaml}};
    // The simulator's ground truth (rt/truth/...): flagged, so nobody mistakes it for a
    // measurement when replaying or comparing.
    if (topic.compare(0, 9, "rt/truth/") == 0) d.metadata["magpie_ground_truth"] = "true";
    return d;
  }

  uint64_t LogTimeNs() const { return options.log_clock ? options.log_clock() : WallNs(); }

  RecorderOptions options;
  TopicFilter filter;
  RecordQueue queue;
  fdds::DomainParticipant* participant = nullptr;
  fdds::Subscriber* subscriber = nullptr;
  mutable std::mutex mutex;  // topics, pending, stopping, stats
  std::condition_variable setup_cv;
  std::deque<Discovered> pending;
  bool stopping = false;
  std::map<std::string, std::unique_ptr<TopicState>> topics;
  std::map<Guid, bool> writer_transient_local;  // every discovered writer's durability
  std::thread setup_thread;
  std::unique_ptr<RecordWriter> writer;  // the writer thread
  Tap tap;
  bool tap_added = false;
  std::atomic<uint64_t> tapped_count{0};
};

std::unique_ptr<Recorder> Recorder::Create(const RecorderOptions& options, std::string* error) {
  auto fail = [error](const std::string& m) {
    if (error) *error = m;
    return nullptr;
  };
  if (options.output.empty()) return fail("output: expected a file name, got nothing");
  if (options.compression != "zstd" && options.compression != "lz4" && options.compression != "none") {
    return fail("compression: expected zstd, lz4 or none, got '" + options.compression + "'");
  }
  if (options.domain_id < 0 || options.domain_id > 232) {
    return fail("domain: expected an integer in [0, 232], got " + std::to_string(options.domain_id));
  }
  if (options.queue_bytes < (1u << 20)) return fail("queue: expected at least 1 MB");
  if (!(options.flush_period_s > 0.0)) return fail("flush period: expected > 0 s");
  if (options.split_duration_s < 0.0) return fail("split duration: expected >= 0 s");
  std::unique_ptr<Recorder> r(new Recorder(options));
  r->impl_ = std::make_unique<Impl>(options);
  std::string e;
  if (!r->impl_->filter.Init(options.topics, &e)) return fail(e);
  return r;
}

Recorder::Recorder(const RecorderOptions& options) : options_(options) {}

Recorder::~Recorder() { Stop(); }

bool Recorder::Start(std::string* error) {
  Impl& m = *impl_;
  if (!m.writer->Start(error)) return false;
  // Before the participant: a tapped writer's samples reach the tap from its next publication
  // on, before any DDS reader of ours could match it.
  if (options_.tap_context != nullptr) {
    options_.tap_context->AddTap(&m.tap, options_.tap_group);
    m.tap_added = true;
  }
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos pqos = fdds::PARTICIPANT_QOS_DEFAULT;
  if (!options_.qos_file.empty()) {
    std::string e;
    if (!runtime::LoadQosProfiles(options_.qos_file, &e) ||
        factory->get_participant_qos_from_profile(options_.participant_profile, pqos) !=
            ReturnCode_t::RETCODE_OK) {
      if (error) *error = options_.qos_file + ": participant profile '" + options_.participant_profile + "' not found" + (e.empty() ? "" : ": " + e);
      return false;
    }
  }
  pqos.name("magpie_record");
  if (options_.security.enabled()) {
    if (!runtime::CheckEnclave(options_.security, static_cast<int64_t>(std::time(nullptr)), error)) return false;
    runtime::ApplySecurity(options_.security, &pqos);
  }
  m.participant = factory->create_participant(options_.domain_id, pqos, &m,
                                              fdds::StatusMask::none());
  if (m.participant == nullptr) {
    if (error) *error = "cannot create a DDS participant on domain " + std::to_string(options_.domain_id);
    return false;
  }
  m.subscriber = m.participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  m.setup_thread = std::thread([&m] { m.SetupLoop(); });
  return true;
}

bool Recorder::Stop(std::string* error) {
  if (!impl_) return true;
  Impl& m = *impl_;
  if (m.tap_added) {
    options_.tap_context->RemoveTap(&m.tap);  // no publisher is inside Take once this returns
    m.tap_added = false;
  }
  if (m.participant != nullptr) {
    {
      std::lock_guard<std::mutex> lock(m.mutex);
      m.stopping = true;
    }
    m.setup_cv.notify_all();
    if (m.setup_thread.joinable()) m.setup_thread.join();
    m.participant->set_listener(nullptr);
    m.participant->delete_contained_entities();  // no listener runs after this returns
    fdds::DomainParticipantFactory::get_instance()->delete_participant(m.participant);
    m.participant = nullptr;
  }
  // Closes the queue, writes what it holds and closes the file with its metadata.
  return m.writer->Stop(error);
}

RecorderStats Recorder::stats() const {
  RecorderStats s;
  const Impl& m = *impl_;
  const RecordQueueStats q = m.queue.stats();
  const RecordWriterStats w = m.writer->stats();
  s.recorded = w.written;
  s.dropped = q.dropped;
  s.discarded = w.discarded;
  s.unserialisable = w.unserialisable;
  s.tapped = m.tapped_count.load();
  s.files = w.files;
  s.bytes = w.bytes;
  for (const auto& [topic, n] : w.written_by_topic) s.topics[topic].recorded = n;
  for (const auto& [topic, type] : w.type_by_topic) s.topics[topic].type = type;
  for (const auto& [topic, n] : q.dropped_by_topic) s.topics[topic].dropped = n;
  std::lock_guard<std::mutex> lock(m.mutex);
  for (const auto& [name, t] : m.topics) s.topics[name].type = t->type;
  return s;
}

bool Recorder::WaitForTopics(const std::vector<std::string>& wanted, double timeout_s,
                             std::string* missing) const {
  const Impl& m = *impl_;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  for (;;) {
    std::string not_matched;
    {
      std::lock_guard<std::mutex> lock(m.mutex);
      for (const std::string& topic : wanted) {
        auto it = m.topics.find(topic);
        fdds::SubscriptionMatchedStatus st;
        const bool matched =
            it != m.topics.end() &&
            (it->second->has_tapped_writer ||
             (it->second->reader != nullptr &&
              it->second->reader->get_subscription_matched_status(st) == ReturnCode_t::RETCODE_OK &&
              st.current_count > 0));
        if (!matched) not_matched += (not_matched.empty() ? "" : ", ") + topic;
      }
    }
    if (not_matched.empty()) return true;
    if (std::chrono::steady_clock::now() >= deadline) {
      if (missing) *missing = not_matched;
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

int Recorder::matched_writers(const std::string& topic) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  auto it = impl_->topics.find(topic);
  fdds::SubscriptionMatchedStatus st;
  if (it == impl_->topics.end() || it->second->reader == nullptr ||
      it->second->reader->get_subscription_matched_status(st) != ReturnCode_t::RETCODE_OK) {
    return 0;
  }
  return st.current_count;
}

size_t Recorder::subscribed() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->topics.size();
}

}  // namespace magpie::recording
