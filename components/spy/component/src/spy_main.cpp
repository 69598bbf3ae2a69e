// magpie_spy: what `ros2 topic` and `ros2 node` give a ROS user, on plain Fast DDS, for a running
// team, a simulated mission or a recorded replay. See docs/spy.md.
//   magpie_spy list [-v] | info TOPIC | echo TOPIC [--once] [--field a.b] | hz TOPIC | bw TOPIC
//              | agents   [--domain N] [--qos FILE --profile NAME] [--wait S]
// It registers none of the types it meets ahead of time: it learns topics and types from
// discovery and reads samples through a pass-through type (the exact CDR bytes), decoded with
// the type's IDL (magpie/msgs/schemas.hpp); a type it does not know is shown as bytes.
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/attributes/ServerAttributes.h>
#include <fastrtps/utils/IPLocator.h>
#include <signal.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "magpie/msgs/schemas.hpp"
#include "magpie/msgs/type_registry.hpp"
#include "magpie/recording/raw_type.hpp"
#include "magpie/runtime/guarded_type.hpp"
#include "magpie/runtime/qos.hpp"
#include "magpie/runtime/security.hpp"
#include "magpie/cdr/cdr_printer.hpp"
#include "magpie/spy/rate_window.hpp"
#include "magpie_msgs/msg/agent_state.hpp"

namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;

namespace {

std::atomic<bool> g_stop{false};

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::string Str(const rtps::GUID_t& g) {
  std::ostringstream s;
  s << g;
  return s.str();
}

struct Endpoint {
  std::string participant;  // its participant's name (the agent id for magpie containers)
  std::string guid;
  bool reliable = false, transient_local = false;
  std::vector<std::string> locators;
};

struct TopicInfo {
  std::string type;
  bool keyed = false;
  std::map<std::string, Endpoint> writers, readers;  // by GUID
};

// The graph from discovery callbacks (DDS threads): participants by GUID prefix, topics.
class Graph final : public fdds::DomainParticipantListener {
 public:
  void on_participant_discovery(fdds::DomainParticipant*, rtps::ParticipantDiscoveryInfo&& info) override {
    std::lock_guard<std::mutex> lock(mutex);
    last_event_ns = NowNs();
    std::ostringstream prefix;
    prefix << info.info.m_guid.guidPrefix;
    if (info.status == rtps::ParticipantDiscoveryInfo::DISCOVERED_PARTICIPANT) {
      participants[prefix.str()] = info.info.m_participantName.to_string();
    }
  }
  void on_publisher_discovery(fdds::DomainParticipant*, rtps::WriterDiscoveryInfo&& info) override {
    const auto& d = info.info;
    Endpoint e = Make(d.guid(), d.m_qos.m_reliability.kind == fdds::RELIABLE_RELIABILITY_QOS,
                      d.m_qos.m_durability.kind != fdds::VOLATILE_DURABILITY_QOS, d.remote_locators());
    std::lock_guard<std::mutex> lock(mutex);
    last_event_ns = NowNs();
    TopicInfo& t = topics[d.topicName().to_string()];
    t.type = d.typeName().to_string();
    t.keyed = d.topicKind() == rtps::WITH_KEY;
    if (info.status == rtps::WriterDiscoveryInfo::DISCOVERED_WRITER) {
      t.writers[e.guid] = e;
    } else if (info.status == rtps::WriterDiscoveryInfo::REMOVED_WRITER) {
      t.writers.erase(e.guid);
    }
  }
  void on_subscriber_discovery(fdds::DomainParticipant*, rtps::ReaderDiscoveryInfo&& info) override {
    const auto& d = info.info;
    Endpoint e = Make(d.guid(), d.m_qos.m_reliability.kind == fdds::RELIABLE_RELIABILITY_QOS,
                      d.m_qos.m_durability.kind != fdds::VOLATILE_DURABILITY_QOS, d.remote_locators());
    std::lock_guard<std::mutex> lock(mutex);
    TopicInfo& t = topics[d.topicName().to_string()];
    if (t.type.empty()) t.type = d.typeName().to_string();
    if (info.status == rtps::ReaderDiscoveryInfo::DISCOVERED_READER) {
      t.readers[e.guid] = e;
    } else if (info.status == rtps::ReaderDiscoveryInfo::REMOVED_READER) {
      t.readers.erase(e.guid);
    }
  }
  // Participant names are filled in at print time (a participant may be discovered after its
  // endpoints' first announcement).
  std::string ParticipantOf(const std::string& guid) const {
    const auto dot = guid.rfind('|');
    auto it = participants.find(dot == std::string::npos ? guid : guid.substr(0, dot));
    return it == participants.end() ? "?" : it->second;
  }

  mutable std::mutex mutex;
  std::map<std::string, std::string> participants;  // GUID prefix text -> name
  std::map<std::string, TopicInfo> topics;
  int64_t last_event_ns = 0;  // the last participant or writer discovered or removed

 private:
  static Endpoint Make(const rtps::GUID_t& guid, bool reliable, bool tl, const rtps::RemoteLocatorList& l) {
    Endpoint e;
    e.guid = Str(guid);
    e.reliable = reliable;
    e.transient_local = tl;
    for (const auto& loc : l.unicast) {
      std::ostringstream s;
      s << loc;
      e.locators.push_back(s.str());
    }
    return e;
  }
};

using magpie::recording::RawSample;
using magpie::recording::RawType;

struct Options {
  int domain = 42;
  std::string qos_file, profile = "magpie_participant";
  std::string server;  // IP:PORT of a discovery server (id 0): the spy is its super client
  std::string keystore, enclave = "tools";  // DDS Security (docs/security.md); keystore empty: off
  double wait_s = 2.0;
  bool verbose = false, once = false;
  std::string field;
  std::vector<std::string> args;
};

class Spy {
 public:
  bool Start(const Options& o, std::string* error) {
    auto* f = fdds::DomainParticipantFactory::get_instance();
    fdds::DomainParticipantQos q = fdds::PARTICIPANT_QOS_DEFAULT;
    if (!o.qos_file.empty()) {
      std::string e;
      if (!magpie::runtime::LoadQosProfiles(o.qos_file, &e) ||
          f->get_participant_qos_from_profile(o.profile, q) != ReturnCode_t::RETCODE_OK) {
        *error = o.qos_file + ": participant profile '" + o.profile + "' not found";
        return false;
      }
    }
    q.name("magpie_spy");
    if (!o.server.empty()) {
      // A super client hears every endpoint the server knows (a plain client only the ones
      // matching its own), as ros2 CLI tools do on a discovery server.
      const auto colon = o.server.rfind(':');
      if (colon == std::string::npos) {
        *error = "--server: expected IP:PORT, got '" + o.server + "'";
        return false;
      }
      rtps::RemoteServerAttributes remote;
      rtps::get_server_client_default_guidPrefix(0, remote.guidPrefix);
      rtps::Locator_t locator;
      rtps::IPLocator::setIPv4(locator, o.server.substr(0, colon));
      locator.port = static_cast<uint32_t>(std::atoi(o.server.c_str() + colon + 1));
      remote.metatrafficUnicastLocatorList.push_back(locator);
      auto& discovery = q.wire_protocol().builtin.discovery_config;
      discovery.discoveryProtocol = rtps::DiscoveryProtocol::SUPER_CLIENT;
      discovery.m_DiscoveryServers.push_back(remote);
    }
    if (!o.keystore.empty()) {
      const magpie::runtime::SecurityOptions sec{o.keystore, o.enclave};
      if (!magpie::runtime::CheckEnclave(sec, static_cast<int64_t>(std::time(nullptr)), error)) return false;
      magpie::runtime::ApplySecurity(sec, &q);
    }
    participant_ = f->create_participant(o.domain, q, &graph_, fdds::StatusMask::none());
    if (participant_ == nullptr) {
      *error = "cannot create a DDS participant on domain " + std::to_string(o.domain);
      return false;
    }
    subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
    return true;
  }
  ~Spy() {
    if (participant_ == nullptr) return;
    participant_->set_listener(nullptr);
    participant_->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }
  Graph& graph() { return graph_; }

  // Waits (up to wait_s) until a writer of `topic` is known; its type and kind.
  bool AwaitTopic(const std::string& topic, double wait_s, TopicInfo* out) {
    const int64_t end = NowNs() + static_cast<int64_t>(wait_s * 1e9);
    while (!g_stop.load()) {
      {
        std::lock_guard<std::mutex> lock(graph_.mutex);
        auto it = graph_.topics.find(topic);
        if (it != graph_.topics.end() && !it->second.writers.empty()) {
          *out = it->second;
          return true;
        }
      }
      if (NowNs() > end) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }

  fdds::DataReader* Reader(const std::string& topic, const TopicInfo& t, bool keep,
                           fdds::DataReaderListener* listener) {
    if (participant_->find_type(t.type).empty()) {
      fdds::TypeSupport support(new RawType(t.type, t.keyed, magpie::msgs::CreateTypeSupport(t.type), keep));
      support.register_type(participant_);
    }
    fdds::Topic* tp = participant_->create_topic(topic, t.type, fdds::TOPIC_QOS_DEFAULT);
    if (tp == nullptr) return nullptr;
    bool reliable = false, tl = false;
    for (const auto& [g, w] : t.writers) {
      reliable = reliable || w.reliable;
      tl = tl || w.transient_local;
    }
    fdds::DataReaderQos q = fdds::DATAREADER_QOS_DEFAULT;
    // Best effort matches every writer; reliable only when every writer is reliable is not
    // needed for a spy: best effort unless the topic is latched (to get the last sample).
    q.reliability().kind = tl && reliable ? fdds::RELIABLE_RELIABILITY_QOS : fdds::BEST_EFFORT_RELIABILITY_QOS;
    q.durability().kind = tl ? fdds::TRANSIENT_LOCAL_DURABILITY_QOS : fdds::VOLATILE_DURABILITY_QOS;
    q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
    q.history().depth = 32;
    q.endpoint().history_memory_policy = rtps::DYNAMIC_REUSABLE_MEMORY_MODE;
    return subscriber_->create_datareader(tp, q, listener, fdds::StatusMask::data_available());
  }

  fdds::DomainParticipant* participant() { return participant_; }
  fdds::Subscriber* subscriber() { return subscriber_; }

 private:
  Graph graph_;
  fdds::DomainParticipant* participant_ = nullptr;
  fdds::Subscriber* subscriber_ = nullptr;
};

void SleepUntilStop(double seconds) {
  const int64_t end = NowNs() + static_cast<int64_t>(seconds * 1e9);
  while (!g_stop.load() && NowNs() < end) std::this_thread::sleep_for(std::chrono::milliseconds(20));
}

int List(Spy& spy, const Options& o) {
  SleepUntilStop(o.wait_s);
  std::lock_guard<std::mutex> lock(spy.graph().mutex);
  for (const auto& [name, t] : spy.graph().topics) {
    std::printf("%-44s %-44s %2zu pub %2zu sub\n", name.c_str(), t.type.c_str(), t.writers.size(),
                t.readers.size());
    if (!o.verbose) continue;
    for (const auto* side : {&t.writers, &t.readers}) {
      for (const auto& [g, e] : *side) {
        std::printf("    %s %-12s %-11s %-15s %s\n", side == &t.writers ? "pub" : "sub",
                    spy.graph().ParticipantOf(g).c_str(), e.reliable ? "reliable" : "best_effort",
                    e.transient_local ? "transient_local" : "volatile", g.c_str());
      }
    }
  }
  return 0;
}

int Info(Spy& spy, const Options& o) {
  SleepUntilStop(o.wait_s);
  const std::string& topic = o.args.at(0);
  std::lock_guard<std::mutex> lock(spy.graph().mutex);
  auto it = spy.graph().topics.find(topic);
  if (it == spy.graph().topics.end()) {
    std::fprintf(stderr, "magpie_spy: no endpoint of %s discovered in %.1f s\n", topic.c_str(), o.wait_s);
    return 1;
  }
  const TopicInfo& t = it->second;
  std::printf("topic: %s\ntype: %s%s\npublishers: %zu\nsubscribers: %zu\n", topic.c_str(), t.type.c_str(),
              t.keyed ? " (keyed)" : "", t.writers.size(), t.readers.size());
  for (const auto* side : {&t.writers, &t.readers}) {
    for (const auto& [g, e] : *side) {
      std::printf("\n  %s\n    participant: %s\n    guid: %s\n    reliability: %s\n    durability: %s\n",
                  side == &t.writers ? "publisher" : "subscriber", spy.graph().ParticipantOf(g).c_str(),
                  g.c_str(), e.reliable ? "reliable" : "best_effort",
                  e.transient_local ? "transient_local" : "volatile");
      for (const auto& l : e.locators) std::printf("    locator: %s\n", l.c_str());
    }
  }
  return 0;
}

class SampleListener final : public fdds::DataReaderListener {
 public:
  std::function<void(const RawSample&, const fdds::SampleInfo&)> on_sample;
  void on_data_available(fdds::DataReader* reader) override {
    fdds::SampleInfo info;
    while (reader->take_next_sample(&raw_, &info) == ReturnCode_t::RETCODE_OK) {
      if (info.valid_data) on_sample(raw_, info);
    }
  }

 private:
  RawSample raw_;
};

int Echo(Spy& spy, const Options& o) {
  const std::string& topic = o.args.at(0);
  TopicInfo t;
  if (!spy.AwaitTopic(topic, std::max(o.wait_s, 5.0), &t)) {
    std::fprintf(stderr, "magpie_spy: no writer of %s discovered\n", topic.c_str());
    return 1;
  }
  magpie::cdr::IdlTypes types;
  const magpie::msgs::TypeSchema* schema = magpie::msgs::FindSchema(t.type);
  std::string error;
  const bool known = schema != nullptr && types.Parse(schema->ros2idl, &error);
  if (!known) {
    std::fprintf(stderr, "magpie_spy: %s: type %s is not one of magpie's: samples shown as bytes\n",
                 topic.c_str(), t.type.c_str());
  }
  magpie::cdr::PrintOptions po;
  po.field = o.field;
  std::mutex out_mutex;
  std::atomic<int> printed{0};
  SampleListener listener;
  listener.on_sample = [&](const RawSample& raw, const fdds::SampleInfo&) {
    if (o.once && printed.load() > 0) return;
    std::string text;
    if (known) {
      std::string e;
      if (!magpie::cdr::PrintCdr(types, schema->name, raw.data.data(), raw.data.size(), po, &text, &e)) {
        text = "# cannot decode (" + e + ")\n";
      }
    } else {
      std::ostringstream s;
      s << "bytes: " << raw.data.size() << "\ndata: [";
      for (size_t i = 0; i < raw.data.size() && i < 64; ++i) {
        char b[4];
        std::snprintf(b, sizeof b, "%02x", raw.data[i]);
        s << (i ? " " : "") << b;
      }
      s << (raw.data.size() > 64 ? " ...]\n" : "]\n");
      text = s.str();
    }
    std::lock_guard<std::mutex> lock(out_mutex);
    std::fputs(text.c_str(), stdout);
    std::fputs("---\n", stdout);
    std::fflush(stdout);
    ++printed;
  };
  if (spy.Reader(topic, t, true, &listener) == nullptr) {
    std::fprintf(stderr, "magpie_spy: cannot subscribe to %s\n", topic.c_str());
    return 1;
  }
  while (!g_stop.load() && !(o.once && printed.load() > 0)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  spy.participant()->delete_contained_entities();  // no callback after this
  return 0;
}

// Samples a writer wrote that never reached the listener: gaps in each writer's RTPS sequence
// numbers (one per write) after its first sample here. It cannot tell where a sample was lost:
// on the way (a fragment of a best-effort sample missed), in the transport's queue, or replaced
// in the reader's history (keep-last 32) because the listener fell behind.
class SequenceGaps {
 public:
  void Add(const fdds::SampleInfo& info) {
    ++seen_;
    const uint64_t sn = info.sample_identity.sequence_number().to64long();
    auto [it, first] = last_.try_emplace(info.sample_identity.writer_guid(), sn);
    if (!first && sn > it->second) {
      lost_ += sn - it->second - 1;
      it->second = sn;
    }
  }
  uint64_t seen() const { return seen_; }
  uint64_t lost() const { return lost_; }

 private:
  std::map<rtps::GUID_t, uint64_t> last_;
  uint64_t seen_ = 0, lost_ = 0;
};

int Rate(Spy& spy, const Options& o, bool bandwidth) {
  const std::string& topic = o.args.at(0);
  TopicInfo t;
  if (!spy.AwaitTopic(topic, std::max(o.wait_s, 5.0), &t)) {
    std::fprintf(stderr, "magpie_spy: no writer of %s discovered\n", topic.c_str());
    return 1;
  }
  std::mutex mutex;
  magpie::spy::RateWindow window;
  SequenceGaps gaps;
  SampleListener listener;
  listener.on_sample = [&](const RawSample& raw, const fdds::SampleInfo& info) {
    std::lock_guard<std::mutex> lock(mutex);
    window.Add(NowNs(), raw.size);
    gaps.Add(info);
  };
  if (spy.Reader(topic, t, false, &listener) == nullptr) return 1;
  while (!g_stop.load()) {
    SleepUntilStop(1.0);
    magpie::spy::RateSummary s;
    unsigned long long seen = 0, lost = 0;
    {
      std::lock_guard<std::mutex> lock(mutex);
      s = window.Summary();
      seen = gaps.seen();
      lost = gaps.lost();
    }
    if (bandwidth) {
      std::printf("%.2f MB/s from %zu messages, mean size %.0f B, %llu lost\n", 1e-6 * s.bytes_per_s,
                  s.samples, s.mean_bytes, lost);
    } else {
      std::printf("average rate: %.3f\n\tmin: %.3fs max: %.3fs std dev: %.5fs window: %zu\n", s.rate_hz,
                  s.min_s, s.max_s, s.stddev_s, s.samples);
      std::printf("\tseen: %llu lost: %llu\n", seen, lost);
    }
    std::fflush(stdout);
  }
  spy.participant()->delete_contained_entities();
  return 0;
}

const char* ModeName(int m) {
  static const char* names[] = {"idle", "take_off", "explore", "servo", "grasp", "deliver",
                                "release", "land", "landed", "failsafe", "paused", "return"};
  return m >= 0 && m < 12 ? names[m] : "?";
}
const char* HealthName(int h) {
  static const char* names[] = {"not_initialised", "nominal", "gnss_lost", "vio_lost", "degraded"};
  return h >= 0 && h < 5 ? names[h] : "?";
}

int Agents(Spy& spy, const Options& o) {
  fdds::TypeSupport type(new magpie::runtime::GuardedType(std::make_unique<magpie_msgs::msg::AgentStatePubSubType>()));
  type.register_type(spy.participant());
  fdds::Topic* t = spy.participant()->create_topic("rt/swarm/agent_state", type.get_type_name(),
                                                   fdds::TOPIC_QOS_DEFAULT);
  fdds::DataReaderQos q = fdds::DATAREADER_QOS_DEFAULT;
  q.reliability().kind = fdds::BEST_EFFORT_RELIABILITY_QOS;
  q.history().depth = 1;
  fdds::DataReader* reader = spy.subscriber()->create_datareader(t, q);
  if (reader == nullptr) return 1;
  std::map<std::string, std::pair<magpie_msgs::msg::AgentState, int64_t>> latest;
  std::set<std::string> heard;  // GUIDs of the writers a state came from
  auto take = [&] {
    magpie_msgs::msg::AgentState s;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      latest[s.agent_id()] = {s, NowNs()};
      heard.insert(Str(rtps::iHandle2GUID(info.publication_handle)));
    }
  };
  auto print = [&] {
    std::printf("%-8s %-9s %7s %8s %-16s %22s %6s %s\n", "agent", "mode", "battery", "voltage",
                "health", "position [m]", "age_s", "claim");
    for (const auto& [id, entry] : latest) {
      const auto& a = entry.first;
      char pos[64];
      std::snprintf(pos, sizeof pos, "(%.1f, %.1f, %.1f)", a.position().x(), a.position().y(), a.position().z());
      const std::string claim =
          a.has_claim() ? a.claim_color() + (a.claim_carrying() ? " (carrying)" : "") : "-";
      std::printf("%-8s %-9s %6.0f%% %7.2fV %-16s %22s %6.1f %s\n", id.c_str(), ModeName(a.mode()),
                  100.0 * a.battery_percentage(), a.battery_voltage(), HealthName(a.estimator_health()), pos,
                  1e-9 * static_cast<double>(NowNs() - entry.second), claim.c_str());
    }
    std::printf("\n");
    std::fflush(stdout);
  };
  if (o.once) {
    // Each agent's writer is discovered on its own, so the first state says nothing about the
    // rest of the team. Printed once a state came from every discovered writer of the topic and
    // discovery has been quiet for 5 s (a participant found late announces its writers after
    // it, seconds later on a loaded machine). Nothing after --wait: nothing printed; otherwise
    // at the latest 5 s after --wait, with what arrived by then.
    const int64_t start = NowNs();
    const int64_t wait_ns = static_cast<int64_t>(o.wait_s * 1e9);
    const int64_t quiet_ns = 5'000'000'000;
    while (!g_stop.load()) {
      SleepUntilStop(0.1);
      take();
      const int64_t now = NowNs();
      if (latest.empty()) {
        if (now - start > wait_ns) break;
        continue;
      }
      if (now - start > wait_ns + 5'000'000'000) break;
      bool all_heard = true;
      int64_t last_event = 0;
      {
        std::lock_guard<std::mutex> lock(spy.graph().mutex);
        last_event = spy.graph().last_event_ns;
        const auto it = spy.graph().topics.find("rt/swarm/agent_state");
        if (it != spy.graph().topics.end()) {
          for (const auto& [guid, endpoint] : it->second.writers) all_heard = all_heard && heard.count(guid) > 0;
        }
      }
      if (all_heard && now - last_event > quiet_ns) break;
    }
    print();
    return latest.empty() ? 1 : 0;
  }
  while (!g_stop.load()) {
    SleepUntilStop(1.0);
    take();
    print();
  }
  return 0;
}

void Usage(FILE* out) {
  std::fprintf(out,
      "usage: magpie_spy list [-v]            topics with type, publishers, subscribers (-v: QoS, who)\n"
      "       magpie_spy info TOPIC           endpoints of a topic with QoS, participant and locators\n"
      "       magpie_spy echo TOPIC [--once] [--field a.b]   samples as YAML-like text\n"
      "       magpie_spy hz TOPIC             rate (as ros2 topic hz), samples seen and lost\n"
      "       magpie_spy bw TOPIC             bandwidth, samples lost\n"
      "       magpie_spy agents [--once]      the team: every AgentState (mode, battery, health, age)\n"
      "options: --domain N (default 42), --qos FILE.xml [--profile NAME], --wait S (discovery, default 2),\n"
      "         --server IP:PORT (super client of a discovery server with id 0),\n"
      "         --keystore DIR [--enclave NAME] (DDS Security with that enclave, default tools)\n"
      "Topics are DDS names (rt/mav1/odometry); ROS names (/mav1/odometry) are accepted too.\n");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) == "-h" || std::string(argv[1]) == "--help") {
    Usage(argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  const std::string command = argv[1];
  Options o;
  bool enclave_given = false;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "magpie_spy: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--domain") {
      o.domain = std::atoi(next().c_str());
    } else if (a == "--qos") {
      o.qos_file = next();
    } else if (a == "--profile") {
      o.profile = next();
    } else if (a == "--server") {
      o.server = next();
    } else if (a == "--keystore") {
      o.keystore = next();
    } else if (a == "--enclave") {
      o.enclave = next();
      enclave_given = true;
    } else if (a == "--wait") {
      o.wait_s = std::atof(next().c_str());
    } else if (a == "-v" || a == "--verbose") {
      o.verbose = true;
    } else if (a == "--once") {
      o.once = true;
    } else if (a == "--field") {
      o.field = next();
    } else if (!a.empty() && a[0] != '-') {
      // ROS names are accepted: /mav1/odometry -> rt/mav1/odometry.
      o.args.push_back(a[0] == '/' ? "rt" + a : a);
    } else {
      std::fprintf(stderr, "magpie_spy: unexpected argument '%s'\n", a.c_str());
      Usage(stderr);
      return 2;
    }
  }
  if (enclave_given && o.keystore.empty()) {
    std::fprintf(stderr, "magpie_spy: --enclave needs --keystore DIR (the team keystore it is in)\n");
    return 2;
  }
  static const std::set<std::string> with_topic = {"info", "echo", "hz", "bw"};
  static const std::set<std::string> commands = {"list", "info", "echo", "hz", "bw", "agents"};
  if (!commands.count(command) || (with_topic.count(command) && o.args.size() != 1) ||
      (!with_topic.count(command) && !o.args.empty()) || o.domain < 0 || o.domain > 232) {
    Usage(stderr);
    return 2;
  }
  struct sigaction sa {};
  sa.sa_handler = [](int) { g_stop.store(true); };
  sigemptyset(&sa.sa_mask);
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
  Spy spy;
  std::string error;
  if (!spy.Start(o, &error)) {
    std::fprintf(stderr, "magpie_spy: %s\n", error.c_str());
    return 1;
  }
  if (command == "list") return List(spy, o);
  if (command == "info") return Info(spy, o);
  if (command == "echo") return Echo(spy, o);
  if (command == "hz") return Rate(spy, o, false);
  if (command == "bw") return Rate(spy, o, true);
  return Agents(spy, o);
}
