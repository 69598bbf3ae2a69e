#include "magpie/bridge/bridge.hpp"

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/common/SerializedPayload.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <ctime>
#include <deque>
#include <map>
#include <mutex>
#include <thread>

#include "magpie/bridge/operator_page.hpp"
#include "magpie/msgs/schemas.hpp"
#include "magpie/msgs/type_registry.hpp"
#include "magpie/recording/raw_type.hpp"
#include "magpie/runtime/guarded_type.hpp"
#include "magpie/runtime/qos.hpp"
#include "magpie_msgs/msg/agent_state.hpp"
#include "magpie_msgs/msg/mission_command.hpp"
#include "magpie_msgs/msg/mission_status.hpp"
#include "magpie_msgs/msg/object_tracks.hpp"
#include "rosgraph_msgs/msg/clock.hpp"

namespace magpie::bridge {
namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;
using recording::RawSample;

namespace {

constexpr const char* kOperatorTopic = "/magpie/operator";
constexpr const char* kSceneTopic = "/magpie/scene";
constexpr const char* kCommandTopic = "/magpie/command";
constexpr const char* kCommandDdsTopic = "rt/swarm/mission_command";

int64_t SystemNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// "rt/mav1/odometry" -> "/mav1/odometry" (ROS 2 names, as ROS 2's foxglove_bridge shows them).
std::string RosName(const std::string& dds_topic) {
  return dds_topic.compare(0, 3, "rt/") == 0 ? dds_topic.substr(2) : dds_topic;
}

// "rt/mav1/mission_status" -> "mav1" (empty for rt/swarm/... and other shapes).
std::string AgentOf(const std::string& dds_topic, const std::string& suffix) {
  if (dds_topic.compare(0, 3, "rt/") != 0 || dds_topic.size() <= 3 + suffix.size() + 1) return "";
  if (dds_topic.compare(dds_topic.size() - suffix.size(), suffix.size(), suffix) != 0) return "";
  const std::string agent = dds_topic.substr(3, dds_topic.size() - 3 - suffix.size() - 1);
  if (agent.empty() || agent.find('/') != std::string::npos || agent == "swarm") return "";
  if (dds_topic[dds_topic.size() - suffix.size() - 1] != '/') return "";
  return agent;
}

// The team view decodes through the receivers' guard (magpie/runtime/guarded_type.hpp): a
// malformed, oversized or non-finite sample is not shown.
template <class T>
bool Decode(const RawSample& raw, T* out) {
  thread_local runtime::GuardedType type(std::make_unique<typename msgs::PubSubTypeOf<T>::type>());
  rtps::SerializedPayload_t payload(static_cast<uint32_t>(raw.data.size()));
  std::memcpy(payload.data, raw.data.data(), raw.data.size());
  payload.length = static_cast<uint32_t>(raw.data.size());
  return type.deserialize(&payload, out);
}

Eigen::Vector3d V(const geometry_msgs::msg::Point& p) { return {p.x(), p.y(), p.z()}; }
Eigen::Vector3d V(const geometry_msgs::msg::Vector3& p) { return {p.x(), p.y(), p.z()}; }
int64_t Ns(const builtin_interfaces::msg::Time& t) {
  return static_cast<int64_t>(t.sec()) * 1'000'000'000 + t.nanosec();
}

}  // namespace

class Bridge::Impl final : public fdds::DomainParticipantListener {
 public:
  enum class View { kNone, kAgentState, kMissionStatus, kTracks, kClock };

  struct TopicState;
  class ReaderListener final : public fdds::DataReaderListener {
   public:
    ReaderListener(Impl* impl, TopicState* topic) : impl_(impl), topic_(topic) {}
    void on_data_available(fdds::DataReader* reader) override {
      RawSample raw;
      fdds::SampleInfo info;
      while (reader->take_next_sample(&raw, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        if (topic_->view != View::kNone) impl_->OnView(*topic_, raw);
        if (topic_->forwarding.load() && topic_->channel != 0) {
          impl_->server->Publish(topic_->channel, static_cast<uint64_t>(impl_->NowNs()),
                                 raw.data.data(), raw.data.size());
          impl_->forwarded.fetch_add(1, std::memory_order_relaxed);
        }
      }
    }

   private:
    Impl* impl_;
    TopicState* topic_;
  };

  struct TopicState {
    std::string name, type;
    bool keyed = false, reliable = false, transient_local = false;
    uint32_t channel = 0;  // 0: not offered
    View view = View::kNone;
    std::string agent;  // of a per-agent view topic
    std::atomic<bool> forwarding{false};
    fdds::Topic* topic = nullptr;
    fdds::DataReader* reader = nullptr;
    std::unique_ptr<ReaderListener> listener;
  };

  struct Discovered {
    std::string topic, type;
    bool keyed = false, reliable = false, transient_local = false;
  };

  explicit Impl(const BridgeOptions& o) : options(o), view(o.view) { view.SetArena(o.arena); }

  int64_t NowNs() const {
    if (options.clock) return options.clock();
    const int64_t sim = sim_ns.load();
    return sim >= 0 ? sim : SystemNs();
  }

  // ---- DDS side -----------------------------------------------------------------------------

  void on_publisher_discovery(fdds::DomainParticipant*, rtps::WriterDiscoveryInfo&& info) override {
    if (info.status != rtps::WriterDiscoveryInfo::DISCOVERED_WRITER) return;
    Discovered d;
    d.topic = info.info.topicName().to_string();
    d.type = info.info.typeName().to_string();
    d.keyed = info.info.topicKind() == rtps::WITH_KEY;
    d.reliable = info.info.m_qos.m_reliability.kind == fdds::RELIABLE_RELIABILITY_QOS;
    d.transient_local = info.info.m_qos.m_durability.kind != fdds::VOLATILE_DURABILITY_QOS;
    {
      std::lock_guard<std::mutex> lock(mutex);
      pending.push_back(std::move(d));
    }
    cv.notify_one();  // entities are created on the setup thread, never in a DDS callback
  }

  // Setup thread: channels for new topics, readers opened and closed as clients subscribe.
  void SetupLoop() {
    std::unique_lock<std::mutex> lock(mutex);
    while (!stopping) {
      cv.wait(lock, [this] { return stopping || !pending.empty() || !changes.empty(); });
      while (!stopping && !pending.empty()) {
        Discovered d = std::move(pending.front());
        pending.pop_front();
        if (topics.count(d.topic) != 0) continue;
        auto owned = std::make_unique<TopicState>();
        TopicState* t = owned.get();
        t->name = d.topic;
        t->type = d.type;
        t->keyed = d.keyed;
        t->reliable = d.reliable;
        t->transient_local = d.transient_local;
        ClassifyView(t);
        topics[d.topic] = std::move(owned);
        lock.unlock();
        const msgs::TypeSchema* schema = msgs::FindSchema(d.type);
        if (schema == nullptr) {
          unknown_types.fetch_add(1);
        } else if (filter.Selected(d.topic)) {
          foxglove::ChannelInfo c;
          c.topic = RosName(d.topic);
          c.encoding = "cdr";
          c.schema_name = schema->name;
          c.schema = schema->ros2idl;
          c.schema_encoding = "ros2idl";
          const uint32_t id = server->AddChannel(c);
          lock.lock();
          t->channel = id;
          by_channel[id] = t;
          lock.unlock();
        }
        if (t->view != View::kNone) OpenReader(t);
        lock.lock();
      }
      while (!stopping && !changes.empty()) {
        const auto [channel, subscribed] = changes.front();
        changes.pop_front();
        auto it = by_channel.find(channel);
        if (it == by_channel.end()) continue;
        TopicState* t = it->second;
        lock.unlock();
        t->forwarding.store(subscribed);
        if (subscribed && t->reader == nullptr) OpenReader(t);
        if (!subscribed && t->view == View::kNone) CloseReader(t);
        lock.lock();
      }
    }
  }

  void ClassifyView(TopicState* t) {
    if (t->name == "rt/swarm/agent_state" && t->type == "magpie_msgs::msg::dds_::AgentState_") {
      t->view = View::kAgentState;
    } else if (t->name == "rt/clock" && t->type == "rosgraph_msgs::msg::dds_::Clock_") {
      t->view = View::kClock;
    } else if (t->type == "magpie_msgs::msg::dds_::MissionStatus_" &&
               !(t->agent = AgentOf(t->name, "mission_status")).empty()) {
      t->view = View::kMissionStatus;
    } else if (t->type == "magpie_msgs::msg::dds_::ObjectTracks_" &&
               !(t->agent = AgentOf(t->name, "object_tracks")).empty()) {
      t->view = View::kTracks;
    }
  }

  // One pass-through type per DDS type name in this participant (the command writer's too), so
  // every reader and writer here sees bytes.
  bool RegisterRaw(const std::string& type, bool keyed) {
    if (!participant->find_type(type).empty()) return true;
    fdds::TypeSupport support(
        new recording::RawType(type, keyed, msgs::CreateTypeSupport(type)));
    return support.register_type(participant) == ReturnCode_t::RETCODE_OK;
  }

  void OpenReader(TopicState* t) {
    if (t->reader != nullptr) return;
    if (!RegisterRaw(t->type, t->keyed)) return;
    if (t->topic == nullptr) {  // the command topic exists already: our own writer's
      t->topic = t->name == kCommandDdsTopic
                     ? command_topic
                     : participant->create_topic(t->name, t->type, fdds::TOPIC_QOS_DEFAULT);
    }
    if (t->topic == nullptr) return;
    fdds::DataReaderQos qos = fdds::DATAREADER_QOS_DEFAULT;
    qos.reliability().kind =
        t->reliable ? fdds::RELIABLE_RELIABILITY_QOS : fdds::BEST_EFFORT_RELIABILITY_QOS;
    qos.durability().kind = t->transient_local ? fdds::TRANSIENT_LOCAL_DURABILITY_QOS
                                               : fdds::VOLATILE_DURABILITY_QOS;
    qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
    qos.history().depth = t->view == View::kNone ? 4 : 32;
    qos.endpoint().history_memory_policy = rtps::DYNAMIC_REUSABLE_MEMORY_MODE;
    t->listener = std::make_unique<ReaderListener>(this, t);
    t->reader = subscriber->create_datareader(t->topic, qos, t->listener.get(),
                                              fdds::StatusMask::data_available());
    if (t->reader != nullptr) readers.fetch_add(1);
  }

  void CloseReader(TopicState* t) {
    if (t->reader == nullptr) return;
    t->reader->set_listener(nullptr);
    subscriber->delete_datareader(t->reader);
    t->reader = nullptr;
    readers.fetch_sub(1);
  }

  // A sample of a view topic: decoded with the generated type, converted, handed to the view.
  void OnView(const TopicState& t, const RawSample& raw) {
    switch (t.view) {
      case View::kNone:
        return;
      case View::kClock: {
        rosgraph_msgs::msg::Clock m;
        if (Decode(raw, &m)) sim_ns.store(Ns(m.clock()));
        return;
      }
      case View::kAgentState: {
        magpie_msgs::msg::AgentState m;
        if (!Decode(raw, &m)) return Rejected();
        AgentSample s;
        s.id = m.agent_id();
        s.stamp_ns = Ns(m.header().stamp());
        s.p_WB = V(m.position());
        s.v_WB_W = V(m.velocity());
        s.yaw_rad = m.yaw();
        s.position_stddev_m = m.position_stddev();
        s.mode = m.mode();
        s.estimator_health = m.estimator_health();
        s.battery_v = m.battery_voltage();
        s.battery_fraction = m.battery_percentage();
        s.has_claim = m.has_claim();
        s.claim_p_W = V(m.claim_position());
        s.claim_color = m.claim_color();
        s.claim_carrying = m.claim_carrying();
        s.team_index = m.team_index();
        s.sweep_next_index = m.sweep_next_index();
        s.sweep_waypoints = m.sweep_waypoints();
        std::lock_guard<std::mutex> lock(view_mutex);
        view.OnAgentState(s);
        return;
      }
      case View::kMissionStatus: {
        magpie_msgs::msg::MissionStatus m;
        if (!Decode(raw, &m)) return Rejected();
        StatusSample s;
        s.id = m.agent_id().empty() ? t.agent : m.agent_id();
        s.stamp_ns = Ns(m.header().stamp());
        s.state = m.state();
        s.previous_state = m.previous_state();
        s.reason = m.transition_reason();
        s.delivered = m.objects_delivered();
        s.failed_grasps = m.failed_grasps();
        s.sweep_progress = m.sweep_progress();
        s.command_issuer = m.command_issuer();
        s.command_sequence = m.command_sequence();
        s.command = m.command();
        s.command_result = m.command_result();
        std::lock_guard<std::mutex> lock(view_mutex);
        view.OnMissionStatus(s);
        return;
      }
      case View::kTracks: {
        magpie_msgs::msg::ObjectTracks m;
        if (!Decode(raw, &m)) return Rejected();
        std::vector<TrackSample> tracks;
        for (const auto& tr : m.tracks()) {
          if (!tr.confirmed()) continue;
          tracks.push_back(TrackSample{V(tr.position()), V(tr.velocity()), tr.color()});
        }
        std::lock_guard<std::mutex> lock(view_mutex);
        view.OnTracks(t.agent, Ns(m.header().stamp()), tracks);
        return;
      }
    }
  }
  void Rejected() {
    std::lock_guard<std::mutex> lock(view_mutex);
    ++undecodable;
  }

  // ---- WebSocket side -----------------------------------------------------------------------

  void OnSubscription(uint32_t channel, bool subscribed) {
    if (channel == operator_channel || channel == scene_channel) return;
    {
      std::lock_guard<std::mutex> lock(mutex);
      changes.emplace_back(channel, subscribed);
    }
    cv.notify_one();
  }

  void OnClientMessage(const foxglove::ClientChannel& c, const uint8_t* data, size_t size) {
    if (c.topic != kCommandTopic || c.encoding != "json") {
      commands_rejected.fetch_add(1);
      return;
    }
    std::vector<std::string> agents;
    {
      std::lock_guard<std::mutex> lock(view_mutex);
      agents = view.agent_ids();
    }
    uint8_t code = 0;
    std::string target, error;
    if (!ParseOperatorCommand(std::string(reinterpret_cast<const char*>(data), size), agents, &code,
                              &target, &error)) {
      commands_rejected.fetch_add(1);
      std::lock_guard<std::mutex> lock(view_mutex);
      last_command_error = error;
      return;
    }
    magpie_msgs::msg::MissionCommand m;
    const int64_t now = NowNs();
    m.header().stamp().sec(static_cast<int32_t>(now / 1'000'000'000));
    m.header().stamp().nanosec(static_cast<uint32_t>(now % 1'000'000'000));
    m.issuer(options.issuer);
    m.sequence_number(++command_sequence);
    m.command(code);
    m.target(target);
    magpie_msgs::msg::MissionCommandPubSubType type;
    RawSample raw;
    rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&m)());
    if (!type.serialize(&m, &payload)) {
      commands_rejected.fetch_add(1);
      return;
    }
    raw.data.assign(payload.data, payload.data + payload.length);
    std::lock_guard<std::mutex> lock(command_mutex);
    if (command_writer != nullptr && command_writer->write(&raw)) commands_sent.fetch_add(1);
  }

  void ViewLoop() {
    const auto period = std::chrono::duration<double>(1.0 / options.view_rate_hz);
    std::unique_lock<std::mutex> lock(mutex);
    while (!stopping) {
      lock.unlock();
      const int64_t now = NowNs();
      std::string op, scene;
      {
        std::lock_guard<std::mutex> vl(view_mutex);
        view.SetTime(now);
        if (server->HasSubscribers(operator_channel)) op = view.OperatorJson();
        if (server->HasSubscribers(scene_channel)) scene = view.SceneJson();
      }
      const uint64_t t = static_cast<uint64_t>(std::max<int64_t>(now, 0));
      if (!op.empty()) {
        server->Publish(operator_channel, t, reinterpret_cast<const uint8_t*>(op.data()), op.size());
      }
      if (!scene.empty()) {
        server->Publish(scene_channel, t, reinterpret_cast<const uint8_t*>(scene.data()), scene.size());
      }
      server->BroadcastTime(t);
      lock.lock();
      cv_view.wait_for(lock, period, [this] { return stopping; });
    }
  }

  BridgeOptions options;
  recording::TopicFilter filter;
  std::unique_ptr<foxglove::Server> server;
  uint32_t operator_channel = 0, scene_channel = 0;

  fdds::DomainParticipant* participant = nullptr;
  fdds::Subscriber* subscriber = nullptr;
  fdds::Publisher* publisher = nullptr;
  fdds::Topic* command_topic = nullptr;
  std::mutex command_mutex;
  fdds::DataWriter* command_writer = nullptr;
  uint32_t command_sequence = 0;

  mutable std::mutex mutex;  // topics, pending, changes, stopping
  std::condition_variable cv, cv_view;
  bool stopping = false;
  std::deque<Discovered> pending;
  std::deque<std::pair<uint32_t, bool>> changes;
  std::map<std::string, std::unique_ptr<TopicState>> topics;
  std::map<uint32_t, TopicState*> by_channel;
  std::thread setup_thread, view_thread;

  mutable std::mutex view_mutex;  // view, undecodable, last_command_error
  TeamView view;
  uint64_t undecodable = 0;
  std::string last_command_error;

  std::atomic<int64_t> sim_ns{-1};
  std::atomic<uint64_t> forwarded{0}, unknown_types{0}, commands_sent{0}, commands_rejected{0};
  std::atomic<size_t> readers{0};
};

Bridge::Bridge(const BridgeOptions& options) : options_(options) {}

std::unique_ptr<Bridge> Bridge::Create(const BridgeOptions& options, std::string* error) {
  std::string why;
  if (!(options.view_rate_hz > 0.0 && options.view_rate_hz <= 100.0)) {
    why = "view_rate_hz = " + std::to_string(options.view_rate_hz) + ", expected (0, 100] Hz";
  } else if (options.issuer.empty()) {
    why = "issuer is empty, expected the name put into MissionCommand.issuer";
  } else if (const std::string v = options.view.Validate(); !v.empty()) {
    why = "view." + v;
  }
  std::unique_ptr<Bridge> b(new Bridge(options));
  b->impl_ = std::make_unique<Impl>(options);
  if (why.empty() && !b->impl_->filter.Init(options.topics, &why) && why.empty()) why = "topics";
  if (!why.empty()) {
    if (error) *error = why;
    return nullptr;
  }
  return b;
}

Bridge::~Bridge() { Stop(); }

bool Bridge::Start(std::string* error) {
  Impl& m = *impl_;
  foxglove::ServerOptions so = options_.server;
  so.http_files["/"] = foxglove::HttpFile{"text/html; charset=utf-8", std::string(OperatorPage())};
  so.http_files["/index.html"] = so.http_files["/"];
  if (so.client_publish_encodings.empty()) so.client_publish_encodings = {"json"};
  m.server = foxglove::Server::Create(so, error);
  if (!m.server) return false;
  m.operator_channel = m.server->AddChannel(
      {kOperatorTopic, "json", "magpie.OperatorView", OperatorViewSchema(), "jsonschema"});
  m.scene_channel = m.server->AddChannel(
      {kSceneTopic, "json", "foxglove.SceneUpdate", SceneUpdateSchema(), "jsonschema"});
  m.server->SetSubscriptionHandler([&m](uint32_t c, bool s) { m.OnSubscription(c, s); });
  m.server->SetClientMessageHandler(
      [&m](const foxglove::ClientChannel& c, const uint8_t* d, size_t n) { m.OnClientMessage(c, d, n); });

  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos pqos = fdds::PARTICIPANT_QOS_DEFAULT;
  fdds::DataWriterQos wqos = fdds::DATAWRITER_QOS_DEFAULT;
  wqos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  wqos.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
  wqos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  wqos.history().depth = 32;
  if (!options_.qos_file.empty()) {
    std::string e;
    if (!runtime::LoadQosProfiles(options_.qos_file, &e) ||
        factory->get_participant_qos_from_profile(options_.participant_profile, pqos) !=
            ReturnCode_t::RETCODE_OK) {
      if (error) {
        *error = options_.qos_file + ": participant profile '" + options_.participant_profile +
                 "' not found" + (e.empty() ? "" : ": " + e);
      }
      m.server.reset();
      return false;
    }
  }
  pqos.name("magpie_bridge");
  if (options_.security.enabled()) {
    if (!runtime::CheckEnclave(options_.security, static_cast<int64_t>(std::time(nullptr)), error)) {
      m.server.reset();
      return false;
    }
    runtime::ApplySecurity(options_.security, &pqos);
  }
  m.participant = factory->create_participant(options_.domain_id, pqos, &m, fdds::StatusMask::none());
  if (m.participant == nullptr) {
    if (error) {
      *error = "cannot create a DDS participant on domain " + std::to_string(options_.domain_id) +
               (options_.security.enabled() ? " with enclave " + options_.security.EnclaveDir() +
                                                  " (Fast DDS refused it: see its log above)"
                                            : std::string());
    }
    m.server.reset();
    return false;
  }
  m.subscriber = m.participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  m.publisher = m.participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  if (!options_.qos_file.empty()) m.publisher->get_datawriter_qos_from_profile("mission_command", wqos);
  const std::string command_type = "magpie_msgs::msg::dds_::MissionCommand_";
  if (m.RegisterRaw(command_type, false)) {
    m.command_topic = m.participant->create_topic(kCommandDdsTopic, command_type, fdds::TOPIC_QOS_DEFAULT);
  }
  if (m.command_topic != nullptr) {
    std::lock_guard<std::mutex> lock(m.command_mutex);
    m.command_writer = m.publisher->create_datawriter(m.command_topic, wqos);
  }
  if (m.command_writer == nullptr) {
    if (error) *error = "cannot create the writer of " + std::string(kCommandDdsTopic);
    Stop();
    return false;
  }
  m.setup_thread = std::thread([&m] { m.SetupLoop(); });
  m.view_thread = std::thread([&m] { m.ViewLoop(); });
  return true;
}

void Bridge::Stop() {
  if (!impl_) return;
  Impl& m = *impl_;
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    m.stopping = true;
  }
  m.cv.notify_all();
  m.cv_view.notify_all();
  if (m.setup_thread.joinable()) m.setup_thread.join();
  if (m.view_thread.joinable()) m.view_thread.join();
  if (m.participant != nullptr) {
    {
      std::lock_guard<std::mutex> lock(m.command_mutex);
      m.command_writer = nullptr;
    }
    m.participant->set_listener(nullptr);
    m.participant->delete_contained_entities();  // no reader listener runs after this returns
    fdds::DomainParticipantFactory::get_instance()->delete_participant(m.participant);
    m.participant = nullptr;
  }
  m.server.reset();
}

uint16_t Bridge::port() const { return impl_ && impl_->server ? impl_->server->port() : 0; }

BridgeStats Bridge::stats() const {
  BridgeStats s;
  const Impl& m = *impl_;
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    s.channels = m.by_channel.size();
  }
  s.readers = m.readers.load();
  s.forwarded = m.forwarded.load();
  s.unknown_types = m.unknown_types.load();
  s.commands_sent = m.commands_sent.load();
  s.commands_rejected = m.commands_rejected.load();
  {
    std::lock_guard<std::mutex> lock(m.view_mutex);
    s.view_rejected = m.view.rejected() + m.undecodable;
  }
  if (m.server) s.server = m.server->stats();
  return s;
}

}  // namespace magpie::bridge
