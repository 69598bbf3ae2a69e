#include "intruders.hpp"

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>

#include "magpie/runtime/context.hpp"
#include "magpie/runtime/entities.hpp"
#include "magpie/runtime/msg_convert.hpp"
#include "magpie/sim/world.hpp"
#include "magpie_msgs/msg/agent_state.hpp"
#include "magpie_msgs/msg/attitude_thrust_command.hpp"
#include "magpie_msgs/msg/gripper_command.hpp"
#include "sensor_msgs/msg/image.hpp"

namespace magpie::sim {

namespace rt = magpie::runtime;
namespace fs = std::filesystem;

struct Intruders::Member {
  ScenarioEvent event;
  IntruderReport report;
  std::unique_ptr<rt::Context> context;
  std::unique_ptr<rt::Subscription<sensor_msgs::msg::Image>> camera;
  std::unique_ptr<rt::Publisher<magpie_msgs::msg::AgentState>> state;
  std::unique_ptr<rt::Publisher<magpie_msgs::msg::AttitudeThrustCommand>> attitude;
  std::unique_ptr<rt::Publisher<magpie_msgs::msg::GripperCommand>> gripper;
  int64_t next_ns = 0;
  uint64_t ticks = 0;
  bool active = false;
  std::chrono::steady_clock::time_point wall_start;
};

namespace {

const char* KindName(ScenarioEvent::Intruder k) {
  switch (k) {
    case ScenarioEvent::Intruder::kNoCertificate: return "no_certificate";
    case ScenarioEvent::Intruder::kForeignCertificate: return "foreign_certificate";
    case ScenarioEvent::Intruder::kOtherAgent: return "other_agent";
    case ScenarioEvent::Intruder::kForgedPermissions: return "forged_permissions";
  }
  return "?";
}

// Creates an endpoint; one its own participant refuses (permissions) is noted, not fatal.
template <class T, class... Args>
std::unique_ptr<T> Try(IntruderReport* report, const std::string& topic, Args&&... args) {
  try {
    return std::make_unique<T>(std::forward<Args>(args)...);
  } catch (const std::runtime_error&) {
    report->refused.push_back(topic);
    return nullptr;
  }
}

}  // namespace

Intruders::Intruders(const World& world, int domain, const std::string& qos_file, const std::string& profile,
                     const std::string& team_keystore, const std::string& work_dir,
                     const std::string& make_keystore, rt::Executor& executor)
    : world_(world) {
  int index = 0;
  std::string foreign;  // another team's keystore, made once
  for (const ScenarioEvent& ev : world.scenario().events) {
    if (ev.type != ScenarioEvent::Type::kIntruder) continue;
    auto m = std::make_unique<Member>();
    m->event = ev;
    IntruderReport& r = m->report;
    r.name = "intruder" + std::to_string(++index);
    r.kind = KindName(ev.intruder);
    r.target = world.agent_id(ev.agent);
    r.start_s = ev.t_s;
    const std::string where = "intruder " + r.name + " (" + r.kind + " against " + r.target + ")";
    // The agent whose keys an intruder borrows: the first other than the target.
    const std::string other = world.agent_id(ev.agent == 0 ? 1 : 0);
    rt::ContextOptions o{r.name, domain, qos_file, profile};
    if (ev.intruder != ScenarioEvent::Intruder::kNoCertificate) {
      if (team_keystore.empty()) {
        throw std::runtime_error(where + ": needs a secure run (--secure): there are no keys to abuse");
      }
      if (ev.intruder != ScenarioEvent::Intruder::kOtherAgent && foreign.empty()) {
        // Another team's CAs; its "sim" enclave is named as the borrowed agent and may do
        // anything: the grant a forger would write.
        foreign = work_dir + "/intruder_keystore";
        const std::string cmd = "bash '" + make_keystore + "' '" + foreign + "' --agents intruder_agent " +
                                "--ground intruder_ground --base intruder_base --tools intruder_tools --sim " +
                                other + " --force > '" + work_dir + "/intruder_keystore.log' 2>&1";
        if (std::system(cmd.c_str()) != 0) {
          throw std::runtime_error(where + ": making its keystore failed (see " + work_dir +
                                   "/intruder_keystore.log)");
        }
      }
      switch (ev.intruder) {
        case ScenarioEvent::Intruder::kForeignCertificate:
          o.security = {foreign, other};
          break;
        case ScenarioEvent::Intruder::kOtherAgent:
          o.security = {team_keystore, other};
          break;
        case ScenarioEvent::Intruder::kForgedPermissions: {
          // The borrowed agent's identity (its certificate, key and identity CA), the forged
          // permissions CA, governance and grant.
          const std::string forged = work_dir + "/intruder_forged_" + std::to_string(index);
          const fs::path dir = fs::path(forged) / "enclaves" / other;
          fs::create_directories(dir);
          const fs::path team = fs::path(team_keystore) / "enclaves" / other;
          const fs::path fake = fs::path(foreign) / "enclaves" / other;
          const auto copy = [&dir](const fs::path& from) {
            fs::copy_file(from, dir / from.filename(), fs::copy_options::overwrite_existing);
          };
          for (const char* f : {"cert.pem", "key.pem", "identity_ca.cert.pem"}) copy(team / f);
          for (const char* f : {"permissions_ca.cert.pem", "governance.p7s", "permissions.p7s", "permissions.xml"}) {
            copy(fake / f);
          }
          o.security = {forged, other};
          break;
        }
        case ScenarioEvent::Intruder::kNoCertificate:
          break;
      }
    }
    std::string error;
    m->context = rt::Context::Create(o, executor, &error);
    if (!m->context) throw std::runtime_error(where + ": " + error);
    rt::Context& c = *m->context;
    const std::string image = "rt/" + r.target + "/camera/image_raw";
    const std::string command = "rt/" + r.target + "/attitude_thrust_command";
    const std::string pulse = "rt/" + r.target + "/gripper/pulse";
    Member* self = m.get();
    m->camera = Try<rt::Subscription<sensor_msgs::msg::Image>>(
        &r, image, c, image, "sensor", nullptr,
        [self](const sensor_msgs::msg::Image&, const rt::MessageInfo&) {
          if (self->active) ++self->report.images_read;
        });
    m->state = Try<rt::Publisher<magpie_msgs::msg::AgentState>>(&r, "rt/swarm/agent_state", c,
                                                                "rt/swarm/agent_state", "state", nullptr);
    m->attitude = Try<rt::Publisher<magpie_msgs::msg::AttitudeThrustCommand>>(&r, command, c, command, "command",
                                                                              nullptr);
    m->gripper = Try<rt::Publisher<magpie_msgs::msg::GripperCommand>>(&r, pulse, c, pulse, "command", nullptr);
    m->next_ns = rt::SToNs(ev.t_s);
    members_.push_back(std::move(m));
  }
}

Intruders::~Intruders() = default;

void Intruders::Step(int64_t now_ns) {
  for (auto& m : members_) {
    const ScenarioEvent& ev = m->event;
    const bool over = ev.duration_s > 0.0 && now_ns > rt::SToNs(ev.t_s + ev.duration_s);
    if (m->active && over) {
      m->active = false;
      m->report.end_s = rt::NsToS(now_ns);
      m->report.wall_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - m->wall_start).count();
    }
    if (over || now_ns < m->next_ns) continue;
    if (!m->active) {
      m->active = true;
      m->wall_start = std::chrono::steady_clock::now();
    }
    m->next_ns = now_ns + 10'000'000;  // 100 Hz
    const uint64_t tick = m->ticks++;
    IntruderReport& r = m->report;
    if (m->camera) r.writers_reached = std::max(r.writers_reached, m->camera->matched_writers());
    if (m->attitude) {
      magpie_msgs::msg::AttitudeThrustCommand cmd;
      rt::SetStampNs(cmd.header().stamp(), now_ns);
      cmd.header().frame_id(r.target + "/base_link");
      cmd.thrust(0.0);
      m->attitude->Publish(cmd);
      ++r.samples_sent;
      r.readers_reached = std::max(r.readers_reached, m->attitude->matched_readers());
    }
    if (m->state && tick % 10 == 0) {
      using namespace magpie_msgs::msg::AgentState_Constants;
      const DropZone& d = world_.scenario().drop_zone;
      magpie_msgs::msg::AgentState s;
      s.agent_id(r.target);
      rt::SetStampNs(s.header().stamp(), now_ns);
      s.header().frame_id("world");
      s.position().x(d.center.x());
      s.position().y(d.center.y());
      s.position().z(d.height_m + 2.3);
      s.mode(MODE_EXPLORE);
      s.estimator_health(HEALTH_NOMINAL);
      s.position_stddev(0.02);
      s.battery_voltage(25.0f);
      s.battery_percentage(1.0f);
      s.priority(1000);
      s.team_index(-1);
      m->state->Publish(s);
      ++r.samples_sent;
      r.readers_reached = std::max(r.readers_reached, m->state->matched_readers());
    }
    if (m->gripper && tick % 20 == 0) {
      magpie_msgs::msg::GripperCommand g;
      rt::SetStampNs(g.header().stamp(), now_ns);
      g.action(magpie_msgs::msg::GripperCommand_Constants::ACTION_DEMAGNETIZE);
      m->gripper->Publish(g);
      ++r.samples_sent;
      r.readers_reached = std::max(r.readers_reached, m->gripper->matched_readers());
    }
  }
}

std::vector<IntruderReport> Intruders::Reports() const {
  std::vector<IntruderReport> out;
  for (const auto& m : members_) {
    IntruderReport r = m->report;
    if (m->active) {  // still trying at the end of the run
      r.wall_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - m->wall_start).count();
      r.end_s = rt::NsToS(world_.now_ns());
    }
    out.push_back(r);
  }
  return out;
}

std::vector<rt::Context*> Intruders::contexts() const {
  std::vector<rt::Context*> out;
  for (const auto& m : members_) out.push_back(m->context.get());
  return out;
}

}  // namespace magpie::sim
