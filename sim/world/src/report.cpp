#include "magpie/sim/report.hpp"

#include <cmath>
#include <sstream>

namespace magpie::sim {
namespace {

std::string Quote(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      out += ' ';
    } else {
      out += c;
    }
  }
  return out + "\"";
}

std::string Number(double v) {
  if (!std::isfinite(v)) return "null";
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

template <class Map>
std::string Counts(const Map& m) {
  std::string out = "{";
  bool first = true;
  for (const auto& [k, v] : m) {
    out += (first ? "" : ", ") + Quote(k) + ": " + std::to_string(v);
    first = false;
  }
  return out + "}";
}

}  // namespace

std::string ReportJson(const World& world) {
  const Score& score = world.score();
  auto id = [&](int agent) {
    return agent >= 0 && agent < world.num_agents() ? Quote(world.agent_id(agent))
                                                    : std::string("null");
  };
  const double t = world.now_s();
  std::ostringstream o;
  o << "{\n";
  o << "  \"scenario\": " << Quote(world.scenario().name) << ",\n";
  o << "  \"seed\": " << world.scenario().seed << ",\n";
  o << "  \"sim_time_s\": " << Number(t) << ",\n";
  o << "  \"finished\": " << (world.finished() ? "true" : "false") << ",\n";
  o << "  \"objects_total\": " << score.objects_total << ",\n";
  o << "  \"delivered\": " << score.delivered() << ",\n";
  o << "  \"delivered_by_color\": " << Counts(score.delivered_by_color) << ",\n";
  o << "  \"delivered_by_kind\": " << Counts(score.delivered_by_kind) << ",\n";
  o << "  \"deliveries\": [";
  for (size_t i = 0; i < score.deliveries.size(); ++i) {
    const auto& d = score.deliveries[i];
    o << (i ? ", " : "") << "{\"object\": " << d.object_id << ", \"color\": " << Quote(d.color)
      << ", \"kind\": " << Quote(ObjectKindName(d.kind)) << ", \"agent\": " << id(d.agent)
      << ", \"t_s\": " << Number(d.t_s) << "}";
  }
  o << "],\n";
  o << "  \"mission_time_s\": " << Number(score.mission_time_s) << ",\n";
  o << "  \"dropped_outside\": " << score.objects_dropped_outside << ",\n";
  o << "  \"grasp_attempts\": " << score.grasp_attempts << ",\n";
  o << "  \"grasp_failures\": " << score.grasp_failures << ",\n";
  o << "  \"collisions\": [";
  for (size_t i = 0; i < score.collisions.size(); ++i) {
    const auto& c = score.collisions[i];
    o << (i ? ", " : "") << "{\"t_s\": " << Number(c.t_s) << ", \"agent\": " << id(c.agent)
      << ", \"other\": " << (c.other_agent >= 0 ? id(c.other_agent) : Quote("obstacle")) << "}";
  }
  o << "],\n";
  o << "  \"crashes\": [";
  for (size_t i = 0; i < score.crashes.size(); ++i) {
    const auto& c = score.crashes[i];
    o << (i ? ", " : "") << "{\"t_s\": " << Number(c.t_s) << ", \"agent\": " << id(c.agent)
      << ", \"reason\": " << Quote(c.reason) << "}";
  }
  o << "],\n";
  o << "  \"min_separation_m\": " << Number(score.min_separation_m) << ",\n";
  o << "  \"min_separation_airborne_m\": " << Number(score.min_separation_airborne_m) << ",\n";
  o << "  \"agents\": {";
  for (int i = 0; i < world.num_agents(); ++i) {
    const SensorCounts& n = world.sensor_counts(i);
    auto rate = [t](int64_t count) { return Number(t > 0.0 ? count / t : 0.0); };
    o << (i ? ",\n" : "\n") << "    " << Quote(world.agent_id(i))
      << ": {\"battery_soc\": " << Number(world.battery(i).soc())
      << ", \"battery_voltage_v\": " << Number(world.battery(i).voltage_v())
      << ", \"crashed\": " << (world.vehicle_state(i).crashed ? "true" : "false")
      << ", \"sensor_rates_hz\": {\"imu\": " << rate(n.imu)
      << ", \"magnetometer\": " << rate(n.magnetometer) << ", \"vio\": " << rate(n.vio)
      << ", \"gps\": " << rate(n.gps) << ", \"battery\": " << rate(n.battery)
      << ", \"gripper\": " << rate(n.gripper) << "}}";
  }
  o << "\n  }\n}\n";
  return o.str();
}

}  // namespace magpie::sim
