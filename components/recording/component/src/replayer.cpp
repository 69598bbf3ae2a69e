#include "magpie/recording/replayer.hpp"

#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <algorithm>
#include <chrono>
#include <regex>
#include <thread>

#include "magpie/msgs/type_registry.hpp"
#include "magpie/recording/mcap_reader.hpp"
#include "magpie/runtime/qos.hpp"
#include "magpie/recording/raw_type.hpp"
#include "magpie/runtime/clock.hpp"
#include "magpie/runtime/executor.hpp"
#include "rosgraph_msgs/msg/clock.hpp"

namespace magpie::recording {
namespace fdds = eprosima::fastdds::dds;

namespace {
// "/mav1/odometry" (ROS 2 name, as channels carry it) or "rt/mav1/odometry" -> DDS name.
std::string DdsName(const std::string& topic) {
  if (topic.compare(0, 3, "rt/") == 0) return topic;
  return topic.empty() || topic[0] != '/' ? "rt/" + topic : "rt" + topic;
}
// "pkg/msg/Type" -> "pkg::msg::dds_::Type_"; "" if not of that form.
std::string DdsType(const std::string& schema_name) {
  static const std::regex ros("([A-Za-z0-9_]+)/msg/([A-Za-z0-9_]+)");
  std::smatch m;
  if (!std::regex_match(schema_name, m, ros)) return {};
  return m[1].str() + "::msg::dds_::" + m[2].str() + "_";
}
}  // namespace

bool ParseRemap(const std::string& arg, std::map<std::string, std::string>* remap, std::string* error) {
  const auto at = arg.find(":=");
  if (at == std::string::npos || at == 0 || at + 2 >= arg.size()) {
    if (error) *error = "--remap: expected FROM:=TO (topic names), got '" + arg + "'";
    return false;
  }
  (*remap)[DdsName(arg.substr(0, at))] = DdsName(arg.substr(at + 2));
  return true;
}

ReplayQos ParseOfferedQos(const std::string& yaml) {
  ReplayQos q;
  // The first writer's entry: "reliability: 1" reliable, "durability: 1" transient local.
  static const std::regex reliability("reliability: *([0-9]+)"), durability("durability: *([0-9]+)");
  std::smatch m;
  if (std::regex_search(yaml, m, reliability)) q.reliable = m[1].str() == "1";
  if (std::regex_search(yaml, m, durability)) q.transient_local = m[1].str() == "1";
  return q;
}

class Replayer::Impl {
 public:
  struct Writer {
    fdds::Topic* topic = nullptr;
    fdds::DataWriter* writer = nullptr;
    bool ok = false;
  };
  fdds::DomainParticipant* participant = nullptr;
  fdds::Publisher* publisher = nullptr;
  std::map<std::string, Writer> writers;  // by DDS topic
  fdds::DataWriter* clock_writer = nullptr;
  TopicFilter filter;

  ~Impl() {
    if (participant == nullptr) return;
    participant->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(participant);
  }

  // The writer of a recorded channel (created on first use); nullptr when it cannot be (no
  // schema, so no type name).
  fdds::DataWriter* WriterFor(const std::string& topic, const McapChannel& channel,
                              const std::map<uint16_t, McapSchema>& schemas) {
    auto it = writers.find(topic);
    if (it != writers.end()) return it->second.ok ? it->second.writer : nullptr;
    Writer& w = writers[topic];
    auto schema = schemas.find(channel.schema_id);
    if (schema == schemas.end()) return nullptr;
    const std::string type = DdsType(schema->second.name);
    if (type.empty()) return nullptr;
    if (participant->find_type(type).empty()) {
      std::unique_ptr<fdds::TopicDataType> real = msgs::CreateTypeSupport(type);
      const bool keyed = real && real->m_isGetKeyDefined;
      fdds::TypeSupport support(new RawType(type, keyed, std::move(real)));
      if (support.register_type(participant) != ReturnCode_t::RETCODE_OK) return nullptr;
    }
    w.topic = participant->create_topic(topic, type, fdds::TOPIC_QOS_DEFAULT);
    if (w.topic == nullptr) return nullptr;
    auto meta = channel.metadata.find("offered_qos_profiles");
    const ReplayQos q = ParseOfferedQos(meta == channel.metadata.end() ? "" : meta->second);
    fdds::DataWriterQos qos = fdds::DATAWRITER_QOS_DEFAULT;
    qos.reliability().kind = q.reliable ? fdds::RELIABLE_RELIABILITY_QOS : fdds::BEST_EFFORT_RELIABILITY_QOS;
    qos.durability().kind = q.transient_local ? fdds::TRANSIENT_LOCAL_DURABILITY_QOS : fdds::VOLATILE_DURABILITY_QOS;
    qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
    qos.history().depth = q.transient_local ? 1 : 10;
    qos.publish_mode().kind = fdds::SYNCHRONOUS_PUBLISH_MODE;
    qos.endpoint().history_memory_policy = eprosima::fastrtps::rtps::DYNAMIC_REUSABLE_MEMORY_MODE;
    w.writer = publisher->create_datawriter(w.topic, qos);
    w.ok = w.writer != nullptr;
    return w.ok ? w.writer : nullptr;
  }
};

Replayer::Replayer(const ReplayOptions& options) : options_(options) {}
Replayer::~Replayer() = default;

std::unique_ptr<Replayer> Replayer::Create(const ReplayOptions& options, std::string* error) {
  auto fail = [error](const std::string& m) {
    if (error) *error = m;
    return nullptr;
  };
  if (!(options.rate >= 0.0)) return fail("rate: expected a factor >= 0 (0: as fast as possible)");
  if (options.clock && !(options.clock_hz > 0.0)) return fail("clock rate: expected > 0 Hz");
  if (options.domain_id < 0 || options.domain_id > 232) return fail("domain: expected [0, 232]");
  if (!(options.matched_settle_s >= 0.0 && options.matched_settle_s <= 10.0)) {
    return fail("matched_settle_s: expected [0, 10] s");
  }
  if ((options.lockstep_executor == nullptr) != (options.lockstep_clock == nullptr)) {
    return fail("lockstep: expected both an executor and its SimClock, or neither");
  }
  McapReader probe;
  std::string e;
  if (!probe.Open(options.file, &e)) return fail(e);
  std::unique_ptr<Replayer> r(new Replayer(options));
  r->impl_ = std::make_unique<Impl>();
  if (!r->impl_->filter.Init(options.topics, &e)) return fail(e);
  return r;
}

bool Replayer::Run(const std::atomic<bool>* stop, std::string* error) {
  Impl& m = *impl_;
  auto fail = [error](const std::string& e) {
    if (error) *error = e;
    return false;
  };
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos pqos = fdds::PARTICIPANT_QOS_DEFAULT;
  if (!options_.qos_file.empty()) {
    std::string e;
    if (!runtime::LoadQosProfiles(options_.qos_file, &e) ||
        factory->get_participant_qos_from_profile(options_.participant_profile, pqos) != ReturnCode_t::RETCODE_OK) {
      return fail(options_.qos_file + ": participant profile '" + options_.participant_profile + "' not found");
    }
  }
  pqos.name("magpie_replay");
  m.participant = factory->create_participant(options_.domain_id, pqos);
  if (m.participant == nullptr) return fail("cannot create a DDS participant on domain " + std::to_string(options_.domain_id));
  m.publisher = m.participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  if (options_.clock) {
    fdds::TypeSupport clock_type(new rosgraph_msgs::msg::ClockPubSubType());
    clock_type.register_type(m.participant);
    fdds::Topic* t = m.participant->create_topic("rt/clock", clock_type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    fdds::DataWriterQos qos = fdds::DATAWRITER_QOS_DEFAULT;
    qos.reliability().kind = fdds::BEST_EFFORT_RELIABILITY_QOS;
    qos.publish_mode().kind = fdds::SYNCHRONOUS_PUBLISH_MODE;
    m.clock_writer = t ? m.publisher->create_datawriter(t, qos) : nullptr;
    if (m.clock_writer == nullptr) return fail("cannot create the rt/clock writer");
  }
  auto mapped = [this](const std::string& channel_topic) {
    const std::string dds = DdsName(channel_topic);
    auto r = options_.remap.find(dds);
    return r == options_.remap.end() ? dds : r->second;
  };
  auto selected = [&m](const std::string& channel_topic) {
    return m.filter.Selected(DdsName(channel_topic));  // selection by recorded name
  };

  McapReader reader;
  std::string e;
  if (!reader.Open(options_.file, &e)) return fail(e);
  McapMessage msg;
  if (options_.wait_for_readers_s > 0.0) {
    // Every channel's writer first (one pass over the file), then until each has a reader.
    McapReader scan;
    if (!scan.Open(options_.file, &e)) return fail(e);
    while (scan.Next(&msg)) {
    }
    for (const auto& [id, ch] : scan.channels()) {
      if (selected(ch.topic)) m.WriterFor(mapped(ch.topic), ch, scan.schemas());
    }
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::duration<double>(options_.wait_for_readers_s);
    for (;;) {
      bool all = true;
      for (auto& [topic, w] : m.writers) {
        fdds::PublicationMatchedStatus s;
        if (w.ok && w.writer->get_publication_matched_status(s) == ReturnCode_t::RETCODE_OK) {
          all = all && s.current_count > 0;
        }
      }
      if (all || std::chrono::steady_clock::now() >= deadline || (stop && stop->load())) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    // The readers' side of the match (their proxies of our writers) completes a little later.
    const auto settle = std::chrono::steady_clock::now() +
                        std::chrono::duration<double>(options_.matched_settle_s);
    while (std::chrono::steady_clock::now() < settle && !(stop && stop->load())) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }

  bool started = false;
  uint64_t t0 = 0, next_clock = 0;
  const uint64_t clock_step = options_.clock ? static_cast<uint64_t>(1e9 / options_.clock_hz) : 0;
  const auto wall0 = std::chrono::steady_clock::now();
  runtime::Executor* executor = options_.lockstep_executor;
  runtime::SimClock* sim_clock = options_.lockstep_clock;
  bool instant_open = false;
  uint64_t instant_ns = 0;
  RawSample raw;
  while (!(stop && stop->load()) && reader.Next(&msg)) {
    const McapChannel& ch = reader.channels().at(msg.channel_id);
    if (!selected(ch.topic)) {
      ++stats_.skipped;
      continue;
    }
    if (!started) {
      started = true;
      t0 = msg.log_time_ns;
      next_clock = t0;
    }
    const uint64_t t = msg.log_time_ns < t0 ? t0 : msg.log_time_ns;
    if (executor != nullptr &&
        (!instant_open || t != instant_ns || !options_.lockstep_group_instants)) {
      // A new instant: the previous one's callbacks, then the timers up to this one, then its
      // time on the clock.
      if (instant_open) executor->SpinSome();
      const auto now = static_cast<uint64_t>(std::max<int64_t>(0, sim_clock->NowNs()));
      if (t > now) {
        executor->SpinLockstep(*sim_clock, static_cast<int64_t>(t));
        if (static_cast<uint64_t>(sim_clock->NowNs()) < t) sim_clock->Set(static_cast<int64_t>(t));
      } else if (t < now) {
        ++stats_.backwards;
      }
      instant_open = true;
      instant_ns = t;
      ++stats_.instants;
    } else if (executor == nullptr && options_.rate > 0.0) {
      std::this_thread::sleep_until(wall0 + std::chrono::nanoseconds(
                                                static_cast<int64_t>((t - t0) / options_.rate)));
    }
    while (options_.clock && next_clock <= t) {
      rosgraph_msgs::msg::Clock c;
      c.clock().sec(static_cast<int32_t>(next_clock / 1000000000ull));
      c.clock().nanosec(static_cast<uint32_t>(next_clock % 1000000000ull));
      m.clock_writer->write(&c);
      next_clock += clock_step;
    }
    const std::string topic = mapped(ch.topic);
    fdds::DataWriter* w = m.WriterFor(topic, ch, reader.schemas());
    if (w == nullptr) {
      ++stats_.skipped;
      continue;
    }
    raw.data = msg.data;
    if (!w->write(&raw)) {
      ++stats_.skipped;
      continue;
    }
    ++stats_.published;
    ++stats_.published_by_topic[topic];
  }
  if (executor != nullptr && instant_open) executor->SpinSome();  // the last instant's callbacks
  stats_.truncated = reader.truncated();
  if (!reader.error().empty()) return fail(reader.error());
  return true;
}

}  // namespace magpie::recording
