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
#include <fastdds/rtps/common/SerializedPayload.h>

#include <chrono>
#include <condition_variable>
#include <cstring>
#include <ctime>
#include <deque>
#include <thread>

#include "magpie/msgs/schemas.hpp"
#include "magpie/msgs/type_registry.hpp"
#include "magpie/recording/record_writer.hpp"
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

struct Discovered {
  std::string topic, type;
  bool keyed = false;
  OfferedQos qos;
};

// "rt/mav1/odometry" -> "/mav1/odometry": channels carry ROS 2 names, as rosbag2 writes them.
std::string RosName(const std::string& dds_topic) {
  return dds_topic.compare(0, 3, "rt/") == 0 ? dds_topic.substr(2) : dds_topic;
}

}  // namespace

class Recorder::Impl final : public fdds::DomainParticipantListener {
 public:
  explicit Impl(const RecorderOptions& o) : options(o), queue(o.queue_bytes) {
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
    std::vector<OfferedQos> writers;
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
    const auto& q = info.info.m_qos;
    d.qos.reliable = q.m_reliability.kind == fdds::RELIABLE_RELIABILITY_QOS;
    d.qos.transient_local = q.m_durability.kind != fdds::VOLATILE_DURABILITY_QOS;
    d.qos.deadline_s = Seconds(q.m_deadline.period);
    d.qos.lifespan_s = Seconds(q.m_lifespan.duration);
    d.qos.manual_by_topic = q.m_liveliness.kind == fdds::MANUAL_BY_TOPIC_LIVELINESS_QOS;
    d.qos.lease_s = Seconds(q.m_liveliness.lease_duration);
    {
      std::lock_guard<std::mutex> lock(mutex);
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
        auto it = topics.find(d.topic);
        if (it != topics.end()) {
          it->second->writers.push_back(d.qos);
          continue;
        }
        // In the map before its reader exists: the writer thread looks samples' topics up there.
        auto owned = std::make_unique<TopicState>();
        TopicState* t = owned.get();
        t->name = d.topic;
        t->type = d.type;
        t->keyed = d.keyed;
        t->bulk = IsBulkType(d.type);
        t->writers.push_back(d.qos);
        topics[d.topic] = std::move(owned);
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
  std::thread setup_thread;
  std::unique_ptr<RecordWriter> writer;  // the writer thread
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
        const bool matched = it != m.topics.end() && it->second->reader != nullptr &&
                             it->second->reader->get_subscription_matched_status(st) ==
                                 ReturnCode_t::RETCODE_OK &&
                             st.current_count > 0;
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

size_t Recorder::subscribed() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->topics.size();
}

}  // namespace magpie::recording
