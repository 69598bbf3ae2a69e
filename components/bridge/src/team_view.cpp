#include "magpie/bridge/team_view.hpp"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

namespace magpie::bridge {
namespace {

using nlohmann::json;

constexpr double kNsPerS = 1e9;

double Round(double v, double step) { return std::round(v / step) * step; }

json Xy(const Eigen::Vector2d& p) { return json::array({Round(p.x(), 0.01), Round(p.y(), 0.01)}); }
json Xyz(const Eigen::Vector3d& p) {
  return json::array({Round(p.x(), 0.01), Round(p.y(), 0.01), Round(p.z(), 0.01)});
}

// foxglove message pieces.
json Time(int64_t ns) {
  if (ns < 0) ns = 0;
  return {{"sec", ns / 1'000'000'000}, {"nsec", ns % 1'000'000'000}};
}
json Point(const Eigen::Vector3d& p) { return {{"x", p.x()}, {"y", p.y()}, {"z", p.z()}}; }
json Pose(const Eigen::Vector3d& p, double yaw = 0.0) {
  return {{"position", Point(p)},
          {"orientation",
           {{"x", 0.0}, {"y", 0.0}, {"z", std::sin(yaw / 2)}, {"w", std::cos(yaw / 2)}}}};
}
json Color(double r, double g, double b, double a = 1.0) {
  return {{"r", r}, {"g", g}, {"b", b}, {"a", a}};
}
json NamedColor(const std::string& name, double a = 1.0) {
  if (name == "red") return Color(0.9, 0.1, 0.1, a);
  if (name == "green") return Color(0.1, 0.75, 0.2, a);
  if (name == "blue") return Color(0.15, 0.35, 0.95, a);
  if (name == "yellow") return Color(0.95, 0.85, 0.1, a);
  if (name == "orange") return Color(1.0, 0.55, 0.0, a);
  return Color(0.7, 0.7, 0.7, a);
}
// A distinct colour per team index.
json TeamColor(int index, double a = 1.0) {
  static const double palette[][3] = {{0.12, 0.47, 0.71}, {1.0, 0.5, 0.05}, {0.17, 0.63, 0.17},
                                      {0.84, 0.15, 0.16}, {0.58, 0.4, 0.74}, {0.55, 0.34, 0.29},
                                      {0.89, 0.47, 0.76}, {0.5, 0.5, 0.5}};
  const auto& c = palette[static_cast<size_t>(std::max(index, 0)) % 8];
  return Color(c[0], c[1], c[2], a);
}
json Entity(const std::string& id, int64_t stamp_ns) {
  return {{"timestamp", Time(stamp_ns)}, {"frame_id", "world"},  {"id", id},
          {"lifetime", Time(0)},         {"frame_locked", false}, {"metadata", json::array()},
          {"arrows", json::array()},     {"cubes", json::array()}, {"spheres", json::array()},
          {"cylinders", json::array()},  {"lines", json::array()}, {"triangles", json::array()},
          {"texts", json::array()},      {"models", json::array()}};
}
json Line(int type, const std::vector<Eigen::Vector3d>& points, const json& color,
          double thickness) {
  json pts = json::array();
  for (const auto& p : points) pts.push_back(Point(p));
  return {{"type", type},         {"pose", Pose(Eigen::Vector3d::Zero())},
          {"thickness", thickness}, {"scale_invariant", false},
          {"points", pts},        {"color", color},
          {"colors", json::array()}, {"indices", json::array()}};
}
json Text(const Eigen::Vector3d& p, const std::string& text) {
  return {{"pose", Pose(p)},       {"billboard", true},
          {"font_size", 14.0},     {"scale_invariant", true},
          {"color", Color(1, 1, 1)}, {"text", text}};
}
json Cube(const Eigen::Vector3d& centre, const Eigen::Vector3d& size, const json& color) {
  return {{"pose", Pose(centre)}, {"size", Point(size)}, {"color", color}};
}

bool Finite(const AgentSample& s) {
  return s.p_WB.allFinite() && s.v_WB_W.allFinite() && std::isfinite(s.yaw_rad) &&
         std::isfinite(s.position_stddev_m) && std::isfinite(s.battery_v) &&
         std::isfinite(s.battery_fraction) && (!s.has_claim || s.claim_p_W.allFinite());
}

}  // namespace

std::string TeamViewOptions::Validate() const {
  std::ostringstream e;
  if (!(path_spacing_m > 0 && path_spacing_m <= 100)) {
    e << "path_spacing_m = " << path_spacing_m << ", expected (0, 100] m";
  } else if (path_points < 2 || path_points > 100000) {
    e << "path_points = " << path_points << ", expected [2, 1e5]";
  } else if (!(object_merge_m > 0 && object_merge_m <= 50)) {
    e << "object_merge_m = " << object_merge_m << ", expected (0, 50] m";
  } else if (!(object_forget_s > 0 && object_forget_s <= 1e5)) {
    e << "object_forget_s = " << object_forget_s << ", expected (0, 1e5] s";
  } else if (max_objects < 1 || max_objects > 100000) {
    e << "max_objects = " << max_objects << ", expected [1, 1e5]";
  } else if (!(agent_stale_s > 0 && agent_stale_s <= 1e3)) {
    e << "agent_stale_s = " << agent_stale_s << ", expected (0, 1e3] s";
  }
  return e.str();
}

std::string ModeCodeName(uint8_t code) {
  static const char* names[] = {"idle",    "take_off", "explore", "servo",  "grasp", "deliver",
                                "release", "land",     "landed",  "failsafe", "paused", "return"};
  if (code < sizeof(names) / sizeof(names[0])) return names[code];
  return "mode_" + std::to_string(code);
}

std::string HealthCodeName(uint8_t code) {
  static const char* names[] = {"not_initialised", "nominal", "gnss_lost", "vio_lost", "degraded"};
  if (code < sizeof(names) / sizeof(names[0])) return names[code];
  return "health_" + std::to_string(code);
}

TeamView::TeamView(const TeamViewOptions& options) : options_(options) {}

bool TeamView::Reject(std::string* why, const std::string& text) {
  ++rejected_;
  if (why) *why = text;
  return false;
}

bool TeamView::OnAgentState(const AgentSample& s, std::string* why) {
  if (s.id.empty()) return Reject(why, "AgentState: agent_id is empty");
  if (!Finite(s)) return Reject(why, "AgentState of " + s.id + ": a non-finite number");
  Agent& a = agents_[s.id];
  if (a.has_state && s.stamp_ns < a.state.stamp_ns) {
    return Reject(why, "AgentState of " + s.id + ": older than the last one");
  }
  a.state = s;
  a.has_state = true;
  if (a.path.empty() || (a.path.back() - s.p_WB).norm() >= options_.path_spacing_m) {
    a.path.push_back(s.p_WB);
    while (a.path.size() > options_.path_points) a.path.pop_front();
  }
  SetTime(s.stamp_ns);
  return true;
}

bool TeamView::OnMissionStatus(const StatusSample& s, std::string* why) {
  if (s.id.empty()) return Reject(why, "MissionStatus: agent_id is empty");
  if (!std::isfinite(s.sweep_progress)) {
    return Reject(why, "MissionStatus of " + s.id + ": sweep_progress is not finite");
  }
  Agent& a = agents_[s.id];
  a.status = s;
  a.has_status = true;
  return true;
}

bool TeamView::OnTracks(const std::string& agent, int64_t stamp_ns,
                        const std::vector<TrackSample>& tracks, std::string* why) {
  if (agent.empty()) return Reject(why, "ObjectTracks: no agent");
  for (const TrackSample& t : tracks) {
    if (!t.p_WO.allFinite()) return Reject(why, "ObjectTracks of " + agent + ": a non-finite position");
  }
  for (const TrackSample& t : tracks) {
    Object* best = nullptr;
    double best_d = options_.object_merge_m;
    for (Object& o : objects_) {
      if (o.color != t.color) continue;
      const double d = (o.p.head<2>() - t.p_WO.head<2>()).norm();
      if (d <= best_d) {
        best_d = d;
        best = &o;
      }
    }
    if (best == nullptr) {
      objects_.push_back(Object{t.p_WO, t.color, agent, stamp_ns, stamp_ns});
      continue;
    }
    best->p = t.p_WO;
    best->seen_by = agent;
    best->last_seen_ns = std::max(best->last_seen_ns, stamp_ns);
  }
  // Forget what nobody saw for long, and the oldest beyond the bound.
  const int64_t forget_ns = static_cast<int64_t>(options_.object_forget_s * kNsPerS);
  const int64_t now = std::max(now_ns_, stamp_ns);
  objects_.erase(std::remove_if(objects_.begin(), objects_.end(),
                                [&](const Object& o) { return now - o.last_seen_ns > forget_ns; }),
                 objects_.end());
  if (objects_.size() > options_.max_objects) {
    std::sort(objects_.begin(), objects_.end(),
              [](const Object& a, const Object& b) { return a.last_seen_ns > b.last_seen_ns; });
    objects_.resize(options_.max_objects);
  }
  SetTime(stamp_ns);
  return true;
}

bool TeamView::InBox(const Eigen::Vector3d& p) const {
  if (arena_.drop_size.x() <= 0 || arena_.drop_size.y() <= 0) return false;
  const Eigen::Vector2d d = (p.head<2>() - arena_.drop_center.head<2>()).cwiseAbs();
  return d.x() <= arena_.drop_size.x() / 2 && d.y() <= arena_.drop_size.y() / 2;
}

std::string TeamView::ClaimedBy(const Object& o) const {
  for (const auto& [id, a] : agents_) {
    if (!a.has_state || !a.state.has_claim || a.state.claim_color != o.color) continue;
    if ((a.state.claim_p_W.head<2>() - o.p.head<2>()).norm() <= options_.object_merge_m) return id;
  }
  return "";
}

std::vector<std::string> TeamView::agent_ids() const {
  std::vector<std::string> ids;
  for (const auto& [id, a] : agents_) ids.push_back(id);
  return ids;
}

std::string TeamView::OperatorJson() const {
  json arena;
  arena["boundary"] = json::array();
  for (const auto& p : arena_.boundary) arena["boundary"].push_back(Xy(p));
  arena["regions"] = json::array();
  for (const auto& r : arena_.regions) {
    json poly = json::array();
    for (const auto& p : r) poly.push_back(Xy(p));
    arena["regions"].push_back(poly);
  }
  arena["drop"] = {{"center", Xyz(arena_.drop_center)}, {"size", Xy(arena_.drop_size)}};
  arena["obstacles"] = json::array();
  for (const Box& b : arena_.obstacles) {
    arena["obstacles"].push_back({{"min", Xyz(b.min)}, {"max", Xyz(b.max)}});
  }
  json agents = json::array();
  uint32_t delivered = 0, failed = 0;
  const int64_t stale_ns = static_cast<int64_t>(options_.agent_stale_s * kNsPerS);
  for (const auto& [id, a] : agents_) {
    json j;
    j["id"] = id;
    j["heard"] = a.has_state;
    if (a.has_state) {
      const AgentSample& s = a.state;
      j["position"] = Xyz(s.p_WB);
      j["velocity"] = Xyz(s.v_WB_W);
      j["yaw"] = Round(s.yaw_rad, 0.001);
      j["position_stddev"] = Round(s.position_stddev_m, 0.001);
      j["mode"] = ModeCodeName(s.mode);
      j["mode_code"] = s.mode;
      j["health"] = HealthCodeName(s.estimator_health);
      j["battery_v"] = Round(s.battery_v, 0.01);
      j["battery"] = Round(s.battery_fraction, 0.001);
      j["team_index"] = s.team_index;
      j["claim"] = s.has_claim ? json{{"position", Xyz(s.claim_p_W)},
                                      {"color", s.claim_color},
                                      {"carrying", s.claim_carrying}}
                               : json(nullptr);
      j["age_s"] = Round(static_cast<double>(now_ns_ - s.stamp_ns) / kNsPerS, 0.01);
      j["stale"] = now_ns_ - s.stamp_ns > stale_ns;
      json path = json::array();
      for (const auto& p : a.path) path.push_back(Xy(p.head<2>()));
      j["path"] = path;
    }
    if (a.has_status) {
      const StatusSample& st = a.status;
      j["state"] = st.state;
      j["reason"] = st.reason;
      j["delivered"] = st.delivered;
      j["failed_grasps"] = st.failed_grasps;
      j["sweep_progress"] = Round(st.sweep_progress, 0.001);
      j["command"] = {{"issuer", st.command_issuer},
                      {"sequence", st.command_sequence},
                      {"code", st.command},
                      {"result", st.command_result}};
      delivered += st.delivered;
      failed += st.failed_grasps;
    }
    agents.push_back(j);
  }
  json objects = json::array();
  for (const Object& o : objects_) {
    objects.push_back({{"position", Xyz(o.p)},
                       {"color", o.color},
                       {"seen_by", o.seen_by},
                       {"claimed_by", ClaimedBy(o)},
                       {"in_box", InBox(o.p)},
                       {"age_s", Round(static_cast<double>(now_ns_ - o.last_seen_ns) / kNsPerS, 0.1)}});
  }
  json out;
  out["time_s"] = Round(static_cast<double>(now_ns_) / kNsPerS, 0.01);
  out["arena"] = arena;
  out["agents"] = agents;
  out["objects"] = objects;
  out["score"] = {{"delivered", delivered}, {"failed_grasps", failed}};
  out["rejected"] = rejected_;
  return out.dump();
}

std::string TeamView::SceneJson() const {
  json entities = json::array();
  {
    json e = Entity("arena", now_ns_);
    std::vector<Eigen::Vector3d> loop;
    for (const auto& p : arena_.boundary) loop.emplace_back(p.x(), p.y(), 0.0);
    if (loop.size() >= 2) e["lines"].push_back(Line(1, loop, Color(1, 1, 1, 0.8), 0.15));
    for (size_t i = 0; i < arena_.regions.size(); ++i) {
      std::vector<Eigen::Vector3d> r;
      for (const auto& p : arena_.regions[i]) r.emplace_back(p.x(), p.y(), 0.02);
      if (r.size() >= 2) e["lines"].push_back(Line(1, r, TeamColor(static_cast<int>(i), 0.6), 0.08));
    }
    if (arena_.drop_size.x() > 0) {
      Eigen::Vector3d c = arena_.drop_center;
      c.z() /= 2;
      e["cubes"].push_back(Cube(c, Eigen::Vector3d(arena_.drop_size.x(), arena_.drop_size.y(),
                                                   std::max(arena_.drop_center.z(), 0.05)),
                                Color(0.9, 0.9, 0.9, 0.35)));
      e["texts"].push_back(Text(arena_.drop_center + Eigen::Vector3d(0, 0, 0.5), "drop box"));
    }
    for (const Box& b : arena_.obstacles) {
      e["cubes"].push_back(Cube((b.min + b.max) / 2, b.max - b.min, Color(0.6, 0.45, 0.3, 0.8)));
    }
    entities.push_back(e);
  }
  int index = 0;
  for (const auto& [id, a] : agents_) {
    ++index;
    if (!a.has_state) continue;
    const AgentSample& s = a.state;
    const int colour = s.team_index >= 0 ? s.team_index : index - 1;
    json e = Entity("agent/" + id, s.stamp_ns);
    e["metadata"].push_back({{"key", "mode"}, {"value", ModeCodeName(s.mode)}});
    e["metadata"].push_back({{"key", "health"}, {"value", HealthCodeName(s.estimator_health)}});
    e["spheres"].push_back({{"pose", Pose(s.p_WB, s.yaw_rad)},
                            {"size", Point(Eigen::Vector3d(1.0, 1.0, 0.3))},
                            {"color", TeamColor(colour)}});
    e["arrows"].push_back({{"pose", Pose(s.p_WB, s.yaw_rad)},
                           {"shaft_length", 0.8},
                           {"shaft_diameter", 0.08},
                           {"head_length", 0.3},
                           {"head_diameter", 0.2},
                           {"color", Color(1, 1, 1)}});
    std::vector<Eigen::Vector3d> path(a.path.begin(), a.path.end());
    path.push_back(s.p_WB);
    e["lines"].push_back(Line(0, path, TeamColor(colour, 0.7), 0.1));
    // Where it heads in the next 2 s at its current velocity.
    e["lines"].push_back(Line(0, {s.p_WB, s.p_WB + 2.0 * s.v_WB_W}, Color(1, 1, 0.2), 0.12));
    if (s.has_claim) {
      e["lines"].push_back(Line(0, {s.p_WB, s.claim_p_W}, NamedColor(s.claim_color, 0.8), 0.05));
    }
    std::string label = id + " " + ModeCodeName(s.mode);
    if (a.has_status) label += " (" + std::to_string(a.status.delivered) + ")";
    e["texts"].push_back(Text(s.p_WB + Eigen::Vector3d(0, 0, 1.0), label));
    entities.push_back(e);
  }
  {
    json e = Entity("objects", now_ns_);
    for (const Object& o : objects_) {
      e["spheres"].push_back({{"pose", Pose(o.p)},
                              {"size", Point(Eigen::Vector3d(0.4, 0.4, 0.1))},
                              {"color", NamedColor(o.color, InBox(o.p) ? 0.4 : 1.0)}});
    }
    entities.push_back(e);
  }
  return json{{"deletions", json::array()}, {"entities", entities}}.dump();
}

bool ParseOperatorCommand(const std::string& text, const std::vector<std::string>& known_agents,
                          uint8_t* code, std::string* target, std::string* error) {
  const json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) {
    *error = "command: not a JSON object, expected {\"command\": ..., \"target\": ...}";
    return false;
  }
  auto c = j.find("command");
  if (c == j.end() || !c->is_string()) {
    *error = "command: missing or not a string, expected start|pause|resume|return_and_land|land";
    return false;
  }
  static const std::pair<const char*, uint8_t> names[] = {
      {"start", 1}, {"pause", 2}, {"resume", 3}, {"return_and_land", 4}, {"land", 5}};
  const std::string name = c->get<std::string>();
  bool found = false;
  for (const auto& [n, v] : names) {
    if (name == n) {
      *code = v;
      found = true;
    }
  }
  if (!found) {
    *error = "command = \"" + name + "\", expected start|pause|resume|return_and_land|land";
    return false;
  }
  target->clear();
  if (auto t = j.find("target"); t != j.end() && !t->is_null()) {
    if (!t->is_string()) {
      *error = "target: not a string, expected \"\" (every agent) or an agent id";
      return false;
    }
    *target = t->get<std::string>();
    if (!target->empty() &&
        std::find(known_agents.begin(), known_agents.end(), *target) == known_agents.end()) {
      *error = "target = \"" + *target + "\", expected \"\" or one of the agents heard so far";
      return false;
    }
  }
  return true;
}

const std::string& OperatorViewSchema() {
  static const std::string s = json{
      {"title", "magpie.OperatorView"},
      {"type", "object"},
      {"properties",
       {{"time_s", {{"type", "number"}}},
        {"arena", {{"type", "object"}}},
        {"agents", {{"type", "array"}, {"items", {{"type", "object"}}}}},
        {"objects", {{"type", "array"}, {"items", {{"type", "object"}}}}},
        {"score", {{"type", "object"}}},
        {"rejected", {{"type", "integer"}}}}}}.dump();
  return s;
}

const std::string& OperatorCommandSchema() {
  static const std::string s =
      json{{"title", "magpie.OperatorCommand"},
           {"type", "object"},
           {"properties",
            {{"command",
              {{"type", "string"},
               {"enum", {"start", "pause", "resume", "return_and_land", "land"}}}},
             {"target", {{"type", "string"}}}}},
           {"required", {"command"}}}.dump();
  return s;
}

const std::string& SceneUpdateSchema() {
  static const std::string s =
      json{{"title", "foxglove.SceneUpdate"},
           {"type", "object"},
           {"properties",
            {{"deletions", {{"type", "array"}, {"items", {{"type", "object"}}}}},
             {"entities", {{"type", "array"}, {"items", {{"type", "object"}}}}}}}}.dump();
  return s;
}

}  // namespace magpie::bridge
