#include "faulty_members.hpp"

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <limits>
#include <stdexcept>

#include "magpie/recording/raw_type.hpp"
#include "magpie/runtime/context.hpp"
#include "magpie/runtime/entities.hpp"
#include "magpie/runtime/msg_convert.hpp"
#include "magpie/sim/world.hpp"
#include "magpie_msgs/msg/agent_state.hpp"
#include "magpie_msgs/msg/object_tracks.hpp"
#include "nav_msgs/msg/odometry.hpp"

namespace magpie::sim {

namespace rt = magpie::runtime;
namespace dds = eprosima::fastdds::dds;
using magpie_msgs::msg::AgentState;

struct FaultyMembers::Member {
  ScenarioEvent event;
  std::string name;
  std::unique_ptr<rt::Context> context;
  std::unique_ptr<rt::Publisher<AgentState>> states;
  std::unique_ptr<rt::Publisher<nav_msgs::msg::Odometry>> odometry;
  std::unique_ptr<rt::Publisher<magpie_msgs::msg::ObjectTracks>> tracks;
  dds::Topic* raw_topic = nullptr;
  dds::DataWriter* raw_writer = nullptr;
  int64_t period_ns = 100'000'000;
  int64_t next_ns = 0;
};

namespace {

AgentState FakeAgent(const std::string& id, int64_t now_ns, const Eigen::Vector3d& p_W) {
  using namespace magpie_msgs::msg::AgentState_Constants;
  AgentState s;
  s.agent_id(id);
  rt::SetStampNs(s.header().stamp(), now_ns);
  s.header().frame_id("world");
  s.position().x(p_W.x());
  s.position().y(p_W.y());
  s.position().z(p_W.z());
  s.mode(MODE_EXPLORE);
  s.estimator_health(HEALTH_NOMINAL);
  s.position_stddev(0.02);
  s.battery_voltage(25.0f);
  s.battery_percentage(1.0f);
  s.priority(1000);  // right of way over every agent of ours
  s.team_index(-1);
  return s;
}

}  // namespace

FaultyMembers::FaultyMembers(const World& world, int domain, const std::string& qos_file,
                             const std::string& profile, rt::Executor& executor)
    : world_(world) {
  int index = 0;
  for (const ScenarioEvent& ev : world.scenario().events) {
    if (ev.type != ScenarioEvent::Type::kFaultyMember) continue;
    auto m = std::make_unique<Member>();
    m->event = ev;
    m->name = "faulty" + std::to_string(++index);
    std::string error;
    m->context = rt::Context::Create({m->name, domain, qos_file, profile}, executor, &error);
    if (!m->context) throw std::runtime_error("faulty member " + m->name + ": " + error);
    const std::string target = ev.agent >= 0 ? world.agent_id(ev.agent) : std::string();
    switch (ev.faulty) {
      case ScenarioEvent::Faulty::kClaimAll:
      case ScenarioEvent::Faulty::kParkedOverDrop:
        m->states = std::make_unique<rt::Publisher<AgentState>>(*m->context, "rt/swarm/agent_state", "state", nullptr);
        break;
      case ScenarioEvent::Faulty::kNanOdometry:
        m->odometry = std::make_unique<rt::Publisher<nav_msgs::msg::Odometry>>(
            *m->context, "rt/" + target + "/odometry", "sensor", nullptr);
        m->period_ns = 10'000'000;
        break;
      case ScenarioEvent::Faulty::kTrackFlood:
        m->tracks = std::make_unique<rt::Publisher<magpie_msgs::msg::ObjectTracks>>(
            *m->context, "rt/" + target + "/object_tracks", "sensor", nullptr);
        m->period_ns = 1'000'000'000;
        break;
      case ScenarioEvent::Faulty::kLongAgentId: {
        // Our own typed writer refuses such a key (GuardedType): the bytes go out raw.
        dds::TypeSupport type(new recording::RawType("magpie_msgs::msg::dds_::AgentState_", true));
        if (type.register_type(m->context->participant()) != ReturnCode_t::RETCODE_OK) {
          throw std::runtime_error("faulty member " + m->name + ": cannot register the raw AgentState type");
        }
        m->raw_topic = m->context->participant()->create_topic("rt/swarm/agent_state", type.get_type_name(),
                                                               dds::TOPIC_QOS_DEFAULT);
        dds::DataWriterQos q;
        if (m->raw_topic == nullptr ||
            m->context->dds_publisher()->get_datawriter_qos_from_profile("state", q) != ReturnCode_t::RETCODE_OK ||
            (m->raw_writer = m->context->dds_publisher()->create_datawriter(m->raw_topic, q)) == nullptr) {
          throw std::runtime_error("faulty member " + m->name + ": cannot create the raw AgentState writer");
        }
        break;
      }
    }
    m->next_ns = rt::SToNs(ev.t_s);
    members_.push_back(std::move(m));
  }
}

FaultyMembers::~FaultyMembers() {
  for (auto& m : members_) {
    if (m->raw_writer != nullptr) m->context->dds_publisher()->delete_datawriter(m->raw_writer);
    if (m->raw_topic != nullptr) m->context->participant()->delete_topic(m->raw_topic);
  }
}

void FaultyMembers::Step(int64_t now_ns) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (auto& m : members_) {
    const ScenarioEvent& ev = m->event;
    if (now_ns < m->next_ns) continue;
    if (ev.duration_s > 0.0 && now_ns > rt::SToNs(ev.t_s + ev.duration_s)) continue;
    m->next_ns = now_ns + m->period_ns;
    switch (ev.faulty) {
      case ScenarioEvent::Faulty::kClaimAll:
        for (const ObjectState& o : world_.objects()) {
          if (o.status == ObjectStatus::kDelivered) continue;
          AgentState s = FakeAgent(m->name + "_" + std::to_string(o.id), now_ns,
                                   Eigen::Vector3d(o.p_W.x(), o.p_W.y(), 14.0));
          s.has_claim(true);
          s.claim_position().x(o.p_W.x());
          s.claim_position().y(o.p_W.y());
          s.claim_position().z(o.p_W.z());
          s.claim_color(o.spec.color);
          s.claim_priority(0.0);
          m->states->Publish(s);
          ++sent_;
        }
        break;
      case ScenarioEvent::Faulty::kParkedOverDrop: {
        const DropZone& d = world_.scenario().drop_zone;
        m->states->Publish(FakeAgent(m->name, now_ns, Eigen::Vector3d(d.center.x(), d.center.y(), d.height_m + 2.3)));
        ++sent_;
        break;
      }
      case ScenarioEvent::Faulty::kNanOdometry: {
        nav_msgs::msg::Odometry o;
        rt::SetStampNs(o.header().stamp(), now_ns);
        o.header().frame_id("world");
        o.child_frame_id("body");
        o.pose().pose().position().x(nan);
        o.pose().pose().orientation().w(1.0);
        m->odometry->Publish(o);
        ++sent_;
        break;
      }
      case ScenarioEvent::Faulty::kTrackFlood: {
        magpie_msgs::msg::ObjectTracks t;
        rt::SetStampNs(t.header().stamp(), now_ns);
        t.header().frame_id("world");
        t.tracks().resize(100000);
        for (size_t i = 0; i < t.tracks().size(); ++i) {
          auto& k = t.tracks()[i];
          k.id(static_cast<uint32_t>(i));
          k.color("red");
          k.confirmed(true);
          k.position().x(static_cast<double>(i % 300) * 0.1);
          k.position().y(static_cast<double>(i / 300) * 0.1);
          k.hits(100);
        }
        m->tracks->Publish(t);
        ++sent_;
        break;
      }
      case ScenarioEvent::Faulty::kLongAgentId: {
        AgentState s = FakeAgent(std::string(400, 'm'), now_ns, Eigen::Vector3d(0.0, 0.0, 14.0));
        magpie_msgs::msg::AgentStatePubSubType type;
        eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&s)());
        if (type.serialize(&s, &payload)) {
          recording::RawSample raw;
          raw.data.assign(payload.data, payload.data + payload.length);
          raw.size = raw.data.size();
          if (m->raw_writer->write(&raw)) ++sent_;
        }
        break;
      }
    }
  }
}

std::vector<rt::Context*> FaultyMembers::contexts() const {
  std::vector<rt::Context*> out;
  for (const auto& m : members_) out.push_back(m->context.get());
  return out;
}

}  // namespace magpie::sim
