#include "magpie/sim/scenario.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "check.hpp"

namespace magpie::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::string Join(const std::vector<std::string>& items) {
  std::string out;
  for (size_t i = 0; i < items.size(); ++i) out += (i ? ", " : "") + items[i];
  return out;
}

std::string Child(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}

std::string Index(const std::string& path, size_t i) {
  return path + "[" + std::to_string(i) + "]";
}

std::string Show(const YAML::Node& n) {
  if (!n.IsDefined() || n.IsNull()) return "nothing";
  if (n.IsScalar()) return "'" + n.Scalar() + "'";
  if (n.IsSequence()) return "a list";
  return "a map";
}

std::string Num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// Collects errors "<file>:<line>: <path>: <problem>".
class Reader {
public:
  Reader(std::string file, std::vector<std::string>* errors)
      : file_(std::move(file)), errors_(errors) {}

  void Error(const YAML::Node& at, const std::string& path, const std::string& message) {
    std::ostringstream s;
    s << file_;
    if (at.IsDefined() && at.Mark().line >= 0) s << ":" << at.Mark().line + 1;
    s << ": " << (path.empty() ? "(top level)" : path) << ": " << message;
    errors_->push_back(s.str());
  }
  size_t error_count() const { return errors_->size(); }

  // `node` must be a map whose keys are all in `allowed`; `required` must be present.
  bool Map(const YAML::Node& node, const std::string& path, const std::vector<std::string>& allowed,
           const std::vector<std::string>& required = {}) {
    if (!node.IsMap()) {
      Error(node, path, "got " + Show(node) + ", expected a map with keys: " + Join(allowed));
      return false;
    }
    bool ok = true;
    std::set<std::string> seen;
    for (auto it = node.begin(); it != node.end(); ++it) {
      const std::string key = it->first.Scalar();
      if (!seen.insert(key).second) {
        Error(it->first, Child(path, key), "duplicate key, expected each key once per map");
        ok = false;
      }
      if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
        Error(it->first, Child(path, key), "unknown key, expected one of: " + Join(allowed));
        ok = false;
      }
    }
    for (const auto& key : required) {
      if (!node[key]) {
        Error(node, Child(path, key), "missing required key, expected it in this map");
        ok = false;
      }
    }
    return ok;
  }

  bool Double(const YAML::Node& n, const std::string& path, double* out, double lo, double hi,
              const char* what = nullptr) {
    double v = 0.0;
    if (!ParseDouble(n, &v)) {
      Error(n, path, "got " + Show(n) + ", expected a number");
      return false;
    }
    if (!std::isfinite(v) || v < lo || v > hi) {
      Error(n, path,
            "got " + Num(v) + ", expected " +
                (what ? std::string(what) : "a number in [" + Num(lo) + ", " + Num(hi) + "]"));
      return false;
    }
    *out = v;
    return true;
  }

  bool Int(const YAML::Node& n, const std::string& path, int64_t* out, int64_t lo, int64_t hi) {
    int64_t v = 0;
    bool parsed = n.IsScalar();
    if (parsed) {
      try {
        v = n.as<int64_t>();
      } catch (const YAML::Exception&) {
        parsed = false;
      }
    }
    if (!parsed) {
      Error(n, path, "got " + Show(n) + ", expected an integer");
      return false;
    }
    if (v < lo || v > hi) {
      Error(n, path,
            "got " + std::to_string(v) + ", expected an integer in [" + std::to_string(lo) + ", " +
                std::to_string(hi) + "]");
      return false;
    }
    *out = v;
    return true;
  }

  bool String(const YAML::Node& n, const std::string& path, std::string* out) {
    if (!n.IsScalar() || n.Scalar().empty()) {
      Error(n, path, "got " + Show(n) + ", expected a non-empty string");
      return false;
    }
    *out = n.Scalar();
    return true;
  }

  bool Choice(const YAML::Node& n, const std::string& path, const std::vector<std::string>& options,
              std::string* out) {
    if (!n.IsScalar() || std::find(options.begin(), options.end(), n.Scalar()) == options.end()) {
      Error(n, path, "got " + Show(n) + ", expected one of: " + Join(options));
      return false;
    }
    *out = n.Scalar();
    return true;
  }

  template <int N>
  bool Vec(const YAML::Node& n, const std::string& path, Eigen::Matrix<double, N, 1>* out,
           double lo = -1e6, double hi = 1e6) {
    if (!n.IsSequence() || n.size() != N) {
      Error(n, path,
            "got " + Show(n) + (n.IsSequence() ? " of " + std::to_string(n.size()) : "") +
                ", expected a list of " + std::to_string(N) + " numbers");
      return false;
    }
    Eigen::Matrix<double, N, 1> v;
    for (int i = 0; i < N; ++i) {
      if (!Double(n[i], Index(path, i), &v[i], lo, hi)) return false;
    }
    *out = v;
    return true;
  }

  bool Polygon(const YAML::Node& n, const std::string& path, Polygon2d* out) {
    if (!n.IsSequence() || n.size() < 3) {
      Error(n, path, "got " + Show(n) + ", expected a list of at least 3 [x, y] points");
      return false;
    }
    Polygon2d poly;
    for (size_t i = 0; i < n.size(); ++i) {
      Eigen::Vector2d p;
      if (!Vec<2>(n[i], Index(path, i), &p)) return false;
      poly.push_back(p);
    }
    if (!IsSimple(poly)) {
      Error(n, path, "edges cross, expected a simple (non-self-intersecting) polygon");
      return false;
    }
    if (SignedArea(poly) <= 0.0) {
      Error(n, path, "vertices are clockwise or collinear, expected a counter-clockwise polygon");
      return false;
    }
    *out = poly;
    return true;
  }

  // Reads an Options struct field by field (VisitFields) and validates the result.
  template <class Opts>
  bool Options(const YAML::Node& n, const std::string& path, Opts* opts) {
    std::vector<std::string> names;
    opts->VisitFields([&](const char* name, auto&) { names.emplace_back(name); });
    if (!Map(n, path, names)) return false;
    const size_t before = error_count();
    opts->VisitFields([&](const char* name, auto& field) {
      const YAML::Node v = n[name];
      if (v) ReadField(v, Child(path, name), &field);
    });
    if (error_count() != before) return false;
    return CheckValid(n, path, *opts);
  }

  template <class Opts>
  bool CheckValid(const YAML::Node& n, const std::string& path, const Opts& opts) {
    const std::string message = opts.Validate();
    if (message.empty()) return true;
    // Validate() says "<field> = <value>, expected ..."; point at the field if it is here.
    const std::string field = message.substr(0, message.find(' '));
    const YAML::Node at = n.IsMap() && n[field] ? n[field] : n;
    std::ostringstream s;
    s << file_;
    if (at.IsDefined() && at.Mark().line >= 0) s << ":" << at.Mark().line + 1;
    s << ": " << Child(path, message);
    errors_->push_back(s.str());
    return false;
  }

private:
  static bool ParseDouble(const YAML::Node& n, double* v) {
    if (!n.IsScalar()) return false;
    try {
      *v = n.as<double>();
      return true;
    } catch (const YAML::Exception&) {
      return false;
    }
  }
  void ReadField(const YAML::Node& n, const std::string& path, double* out) {
    double v;
    if (!ParseDouble(n, &v)) {
      Error(n, path, "got " + Show(n) + ", expected a number");
      return;
    }
    *out = v;  // range checked by Validate()
  }
  void ReadField(const YAML::Node& n, const std::string& path, int* out) {
    int64_t v;
    if (Int(n, path, &v, -1000000, 1000000)) *out = static_cast<int>(v);
  }
  void ReadField(const YAML::Node& n, const std::string& path, Eigen::Vector3d* out) {
    Vec<3>(n, path, out, -1e9, 1e9);
  }

  std::string file_;
  std::vector<std::string>* errors_;
};

// Default options blocks shared by all agents (top level), overridden per agent.
struct AgentDefaults {
  MulticopterParams vehicle;
  BatteryOptions battery;
  SensorSuiteOptions sensors;
  GripperOptions gripper;
  CameraMountOptions camera;
};

bool ReadSensors(Reader& r, const YAML::Node& n, const std::string& path, SensorSuiteOptions* s) {
  if (!r.Map(n, path, {"imu", "magnetometer", "vio", "gps", "battery"})) return false;
  bool ok = true;
  if (n["imu"]) ok &= r.Options(n["imu"], Child(path, "imu"), &s->imu);
  if (n["magnetometer"]) {
    ok &= r.Options(n["magnetometer"], Child(path, "magnetometer"), &s->magnetometer);
  }
  if (n["vio"]) ok &= r.Options(n["vio"], Child(path, "vio"), &s->vio);
  if (n["gps"]) ok &= r.Options(n["gps"], Child(path, "gps"), &s->gps);
  if (n["battery"]) ok &= r.Options(n["battery"], Child(path, "battery"), &s->battery);
  return ok;
}

bool ReadAgentOptions(Reader& r, const YAML::Node& n, const std::string& path, AgentDefaults* d) {
  bool ok = true;
  if (n["vehicle"]) ok &= r.Options(n["vehicle"], Child(path, "vehicle"), &d->vehicle);
  if (n["battery"]) ok &= r.Options(n["battery"], Child(path, "battery"), &d->battery);
  if (n["sensors"]) ok &= ReadSensors(r, n["sensors"], Child(path, "sensors"), &d->sensors);
  if (n["gripper"]) ok &= r.Options(n["gripper"], Child(path, "gripper"), &d->gripper);
  if (n["camera"]) ok &= r.Options(n["camera"], Child(path, "camera"), &d->camera);
  return ok;
}

bool ValidId(const std::string& id) {
  return !id.empty() && std::all_of(id.begin(), id.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
  });
}

struct RandomObjects {
  int64_t count = 0;
  ObjectSpec base;
  std::vector<std::string> colors;
  double min_separation_m = 1.0;
  double margin_m = 1.0;
};

bool ReadObjectFields(Reader& r, const YAML::Node& n, const std::string& path, ObjectSpec* o,
                      bool with_position) {
  bool ok = true;
  if (n["kind"]) {
    std::string kind;
    ok &= r.Choice(n["kind"], Child(path, "kind"), {"static", "moving"}, &kind);
    o->kind = kind == "moving" ? ObjectKind::kMoving : ObjectKind::kStatic;
  }
  if (n["color"]) ok &= r.Choice(n["color"], Child(path, "color"), KnownColors(), &o->color);
  if (n["diameter_m"]) {
    ok &= r.Double(n["diameter_m"], Child(path, "diameter_m"), &o->diameter_m, 0.02, 3.0);
  }
  if (n["thickness_m"]) {
    ok &= r.Double(n["thickness_m"], Child(path, "thickness_m"), &o->thickness_m, 1e-4, 0.5);
  }
  if (n["mass_kg"]) ok &= r.Double(n["mass_kg"], Child(path, "mass_kg"), &o->mass_kg, 0.0, 5.0);
  if (with_position && n["position"]) {
    ok &= r.Vec<2>(n["position"], Child(path, "position"), &o->position);
  }
  if (n["heading_rad"]) {
    ok &= r.Double(n["heading_rad"], Child(path, "heading_rad"), &o->heading_rad, -kPi, kPi);
  }
  if (n["speed_mps"]) {
    if (o->kind != ObjectKind::kMoving) {
      r.Error(n["speed_mps"], Child(path, "speed_mps"),
              "given for a static object, expected it only with kind: moving");
      ok = false;
    } else {
      ok &= r.Double(n["speed_mps"], Child(path, "speed_mps"), &o->speed_mps, 1e-3, 5.0,
                     "a number in (0, 5]");
    }
  } else if (o->kind == ObjectKind::kMoving) {
    r.Error(n, Child(path, "speed_mps"), "missing, expected a speed in (0, 5] for kind: moving");
    ok = false;
  }
  return ok;
}

class Loader {
public:
  Loader(const std::string& file, std::vector<std::string>* errors) : r_(file, errors) {}

  bool Load(const YAML::Node& root, std::optional<uint64_t> seed_override, Scenario* s) {
    if (!root.IsMap()) {
      r_.Error(root, "", "got " + Show(root) + ", expected a map (a scenario file)");
      return false;
    }
    r_.Map(root, "",
           {"name",
            "seed",
            "time_limit_s",
            "physics_rate_hz",
            "geodetic_origin",
            "arena",
            "drop_zone",
            "agents",
            "objects",
            "distractors",
            "moving_objects",
            "obstacles",
            "octomap_resolution_m",
            "environment",
            "vehicle",
            "battery",
            "sensors",
            "gripper",
            "camera",
            "events"},
           {"name", "arena", "drop_zone", "agents", "objects"});
    if (root["name"]) r_.String(root["name"], "name", &s->name);
    if (root["seed"]) {
      int64_t seed = 0;
      if (r_.Int(root["seed"], "seed", &seed, 0, INT64_MAX)) s->seed = static_cast<uint64_t>(seed);
    }
    if (seed_override) s->seed = *seed_override;
    if (root["time_limit_s"]) {
      r_.Double(root["time_limit_s"], "time_limit_s", &s->time_limit_s, 1.0, 36000.0);
    }
    if (root["physics_rate_hz"]) {
      r_.Double(root["physics_rate_hz"], "physics_rate_hz", &s->physics_rate_hz, 200.0, 2000.0);
    }
    if (root["octomap_resolution_m"]) {
      r_.Double(root["octomap_resolution_m"], "octomap_resolution_m", &s->octomap_resolution_m,
                0.01, 5.0);
    }
    ReadOrigin(root["geodetic_origin"], s);
    if (root["arena"]) ReadArena(root["arena"], s);
    if (root["drop_zone"]) ReadDropZone(root["drop_zone"], s);
    AgentDefaults defaults;
    const bool defaults_ok = ReadAgentOptions(r_, root, "", &defaults);
    if (root["agents"]) ReadAgents(root["agents"], defaults, defaults_ok, s);
    if (root["moving_objects"]) {
      r_.Options(root["moving_objects"], "moving_objects", &s->moving_objects);
    }
    ReadObstacles(root["obstacles"], s);
    CheckStartsClearOfObstacles(root["agents"], *s);
    ReadEnvironment(root["environment"], s);
    if (root["objects"])
      ReadObjects(root["objects"], s);  // after the arena, agents and obstacles (placement)
    ReadDistractors(root["distractors"], s);
    ReadEvents(root["events"], s);
    if (!s->regions.empty() && s->regions.size() != s->agents.size()) {
      r_.Error(root["arena"]["regions"], "arena.regions",
               "has " + std::to_string(s->regions.size()) + " regions, expected one per agent (" +
                   std::to_string(s->agents.size()) + ")");
    }
    return r_.error_count() == 0;
  }

private:
  void ReadOrigin(const YAML::Node& n, Scenario* s) {
    if (!n) return;
    if (!r_.Map(n, "geodetic_origin", {"latitude_deg", "longitude_deg", "altitude_m"},
                {"latitude_deg", "longitude_deg"})) {
      return;
    }
    auto& o = s->geodetic_origin;
    r_.Double(n["latitude_deg"], "geodetic_origin.latitude_deg", &o.latitude_deg, -90, 90);
    r_.Double(n["longitude_deg"], "geodetic_origin.longitude_deg", &o.longitude_deg, -180, 180);
    if (n["altitude_m"]) {
      r_.Double(n["altitude_m"], "geodetic_origin.altitude_m", &o.altitude_m, -1e4, 1e5);
    }
  }

  void ReadArena(const YAML::Node& n, Scenario* s) {
    if (!r_.Map(n, "arena", {"boundary", "regions"}, {"boundary"})) return;
    r_.Polygon(n["boundary"], "arena.boundary", &s->boundary);
    const YAML::Node regions = n["regions"];
    if (!regions) return;
    if (!regions.IsSequence()) {
      r_.Error(regions, "arena.regions", "got " + Show(regions) + ", expected a list of polygons");
      return;
    }
    for (size_t i = 0; i < regions.size(); ++i) {
      Polygon2d poly;
      const std::string path = Index("arena.regions", i);
      if (!r_.Polygon(regions[i], path, &poly)) continue;
      for (size_t k = 0; k < poly.size() && s->boundary.size() >= 3; ++k) {
        if (!Contains(s->boundary, poly[k]) && DistanceToBoundary(s->boundary, poly[k]) > 1e-6) {
          r_.Error(regions[i][k], Index(path, k),
                   "lies outside arena.boundary, expected a point "
                   "inside or on the boundary");
          break;
        }
      }
      s->regions.push_back(poly);
    }
  }

  void ReadDropZone(const YAML::Node& n, Scenario* s) {
    if (!r_.Map(n, "drop_zone", {"center", "size", "height_m"}, {"center"})) return;
    r_.Vec<2>(n["center"], "drop_zone.center", &s->drop_zone.center);
    if (n["size"]) r_.Vec<2>(n["size"], "drop_zone.size", &s->drop_zone.size, 0.1, 100.0);
    if (n["height_m"]) {
      r_.Double(n["height_m"], "drop_zone.height_m", &s->drop_zone.height_m, 0.0, 10.0);
    }
  }

  void ReadAgents(const YAML::Node& n, const AgentDefaults& defaults, bool defaults_ok,
                  Scenario* s) {
    if (!n.IsSequence() || n.size() == 0) {
      r_.Error(n, "agents", "got " + Show(n) + ", expected a non-empty list of agents");
      return;
    }
    std::set<std::string> ids;
    for (size_t i = 0; i < n.size(); ++i) {
      const std::string path = Index("agents", i);
      const YAML::Node a = n[i];
      if (!r_.Map(a, path,
                  {"id", "start", "start_yaw_rad", "vehicle", "battery", "sensors", "gripper",
                   "camera"},
                  {"id", "start"})) {
        continue;
      }
      AgentSpec agent;
      if (r_.String(a["id"], Child(path, "id"), &agent.id)) {
        if (!ValidId(agent.id)) {
          r_.Error(a["id"], Child(path, "id"),
                   "got '" + agent.id + "', expected letters, digits and '_' only");
        } else if (!ids.insert(agent.id).second) {
          r_.Error(a["id"], Child(path, "id"),
                   "duplicate id '" + agent.id + "', expected every agent id to be unique");
        }
      }
      r_.Vec<3>(a["start"], Child(path, "start"), &agent.start);
      if (a["start_yaw_rad"]) {
        r_.Double(a["start_yaw_rad"], Child(path, "start_yaw_rad"), &agent.start_yaw_rad, -kPi,
                  kPi);
      }
      AgentDefaults d = defaults;
      if (defaults_ok) ReadAgentOptions(r_, a, path, &d);
      agent.vehicle = d.vehicle;
      agent.battery = d.battery;
      agent.sensors = d.sensors;
      agent.gripper = d.gripper;
      agent.camera = d.camera;
      s->agents.push_back(agent);
    }
    // Vehicles must not start in contact (that would be a collision at t = 0).
    for (size_t i = 0; i < s->agents.size(); ++i) {
      for (size_t j = 0; j < i; ++j) {
        const double d = (s->agents[i].start - s->agents[j].start).norm();
        const double min_d =
            s->agents[i].vehicle.collision_radius_m + s->agents[j].vehicle.collision_radius_m;
        if (d < min_d) {
          r_.Error(n[i]["start"], Index("agents", i) + ".start",
                   "is " + Num(d) + " m from " + s->agents[j].id + ", expected at least " +
                       Num(min_d) + " m (the sum of the collision radii)");
        }
      }
    }
  }

  // A vehicle must not start inside or touching an obstacle (a crash at t = 0, or a vehicle the
  // controller's static constraints cannot get out). Its body at rest: the start point raised by
  // its collision radius.
  void CheckStartsClearOfObstacles(const YAML::Node& n, const Scenario& s) {
    if (!n || !n.IsSequence() || n.size() != s.agents.size()) return;  // already an error
    const Obstacles obstacles(s.boxes, s.cylinders);
    for (size_t i = 0; i < s.agents.size(); ++i) {
      const AgentSpec& a = s.agents[i];
      const double r = a.vehicle.collision_radius_m;
      const double d = obstacles.Distance(a.start + Eigen::Vector3d(0.0, 0.0, r));
      if (d < r) {
        r_.Error(n[i]["start"], Index("agents", i) + ".start",
                 (d <= 0.0 ? std::string("is inside an obstacle") :
                             "is " + Num(d) + " m from an obstacle") +
                     ", expected at least " + Num(r) + " m (the collision radius) from every obstacle");
      }
    }
  }

  void ReadObstacles(const YAML::Node& n, Scenario* s) {
    if (!n) return;
    if (!n.IsSequence()) {
      r_.Error(n, "obstacles",
               "got " + Show(n) +
                   ", expected a list of {box: ...} or "
                   "{cylinder: ...}");
      return;
    }
    for (size_t i = 0; i < n.size(); ++i) {
      const std::string path = Index("obstacles", i);
      const YAML::Node o = n[i];
      if (!r_.Map(o, path, {"box", "cylinder"})) continue;
      if (o.size() != 1) {
        r_.Error(o, path, "expected exactly one of: box, cylinder");
        continue;
      }
      if (o["box"]) {
        const std::string bp = Child(path, "box");
        const YAML::Node b = o["box"];
        if (!r_.Map(b, bp, {"center", "size", "yaw_rad"}, {"center", "size"})) continue;
        BoxObstacle box;
        bool ok = r_.Vec<3>(b["center"], Child(bp, "center"), &box.center_m);
        ok &= r_.Vec<3>(b["size"], Child(bp, "size"), &box.size_m, 1e-3, 1000.0);
        if (b["yaw_rad"])
          ok &= r_.Double(b["yaw_rad"], Child(bp, "yaw_rad"), &box.yaw_rad, -kPi, kPi);
        if (ok) s->boxes.push_back(box);
      } else {
        const std::string cp = Child(path, "cylinder");
        const YAML::Node c = o["cylinder"];
        if (!r_.Map(c, cp, {"center", "radius_m", "height_m", "base_z_m"},
                    {"center", "radius_m", "height_m"})) {
          continue;
        }
        CylinderObstacle cyl;
        bool ok = r_.Vec<2>(c["center"], Child(cp, "center"), &cyl.center_m);
        ok &= r_.Double(c["radius_m"], Child(cp, "radius_m"), &cyl.radius_m, 1e-3, 100.0);
        ok &= r_.Double(c["height_m"], Child(cp, "height_m"), &cyl.height_m, 1e-3, 1000.0);
        if (c["base_z_m"]) {
          ok &= r_.Double(c["base_z_m"], Child(cp, "base_z_m"), &cyl.base_z_m, -100.0, 1000.0);
        }
        if (ok) s->cylinders.push_back(cyl);
      }
    }
  }

  void ReadDistractors(const YAML::Node& n, Scenario* s) {
    if (!n) return;
    if (!n.IsSequence()) {
      r_.Error(n, "distractors", "got " + Show(n) + ", expected a list of distractors");
      return;
    }
    if (s->boundary.size() < 3) return;
    const std::vector<std::string> kinds{"square", "rectangle", "triangle", "stripe"};
    auto kind_of = [&](const std::string& k) {
      return static_cast<DistractorKind>(std::find(kinds.begin(), kinds.end(), k) - kinds.begin());
    };
    common::Rng rng(common::DeriveSeed(s->seed, "scenario/random_distractors"));
    Eigen::Vector2d lo, hi;
    Bounds(s->boundary, &lo, &hi);
    for (size_t i = 0; i < n.size(); ++i) {
      const std::string path = Index("distractors", i);
      const YAML::Node d = n[i];
      if (d.IsMap() && d["random"]) {
        if (!r_.Map(d, path, {"random"})) continue;
        ReadRandomDistractors(d["random"], Child(path, "random"), kinds, lo, hi, rng, s);
        continue;
      }
      if (!r_.Map(d, path, {"kind", "color", "position", "size_m", "aspect", "yaw_rad"},
                  {"kind", "position"})) {
        continue;
      }
      DistractorSpec spec;
      std::string kind;
      bool ok = r_.Choice(d["kind"], Child(path, "kind"), kinds, &kind);
      spec.kind = kind_of(kind);
      if (d["color"]) {
        ok &= r_.Choice(d["color"], Child(path, "color"), KnownDistractorColors(), &spec.color);
      }
      ok &= r_.Vec<2>(d["position"], Child(path, "position"), &spec.position);
      if (d["size_m"]) {
        ok &= r_.Double(d["size_m"], Child(path, "size_m"), &spec.size_m, 1e-3, 100.0);
      }
      if (d["aspect"]) ok &= r_.Double(d["aspect"], Child(path, "aspect"), &spec.aspect, 1e-3, 1.0);
      if (d["yaw_rad"]) {
        ok &= r_.Double(d["yaw_rad"], Child(path, "yaw_rad"), &spec.yaw_rad, -kPi, kPi);
      }
      if (ok) s->distractors.push_back(spec);
    }
  }

  bool NameList(const YAML::Node& list, const std::string& path,
                const std::vector<std::string>& options, std::vector<std::string>* out) {
    if (!list.IsSequence() || list.size() == 0) {
      r_.Error(list, path,
               "got " + Show(list) + ", expected a non-empty list of: " + Join(options));
      return false;
    }
    bool ok = true;
    for (size_t k = 0; k < list.size(); ++k) {
      std::string v;
      if (r_.Choice(list[k], Index(path, k), options, &v)) {
        out->push_back(v);
      } else {
        ok = false;
      }
    }
    return ok;
  }

  void ReadRandomDistractors(const YAML::Node& rn, const std::string& rp,
                             const std::vector<std::string>& kinds, const Eigen::Vector2d& lo,
                             const Eigen::Vector2d& hi, common::Rng& rng, Scenario* s) {
    if (!r_.Map(rn, rp, {"count", "kinds", "colors", "size_m", "aspect"},
                {"count", "kinds", "colors"})) {
      return;
    }
    int64_t count = 0;
    bool ok = r_.Int(rn["count"], Child(rp, "count"), &count, 0, 100000);
    std::vector<std::string> kind_list, color_list;
    ok &= NameList(rn["kinds"], Child(rp, "kinds"), kinds, &kind_list);
    ok &= NameList(rn["colors"], Child(rp, "colors"), KnownDistractorColors(), &color_list);
    Eigen::Vector2d size_range(0.2, 1.0);
    if (rn["size_m"] && r_.Vec<2>(rn["size_m"], Child(rp, "size_m"), &size_range, 1e-3, 100.0)) {
      if (size_range.x() > size_range.y()) {
        r_.Error(rn["size_m"], Child(rp, "size_m"), "min > max, expected [min, max]");
        ok = false;
      }
    } else if (rn["size_m"]) {
      ok = false;
    }
    double aspect = 0.5;
    if (rn["aspect"]) ok &= r_.Double(rn["aspect"], Child(rp, "aspect"), &aspect, 1e-3, 1.0);
    if (!ok) return;
    for (int64_t k = 0; k < count; ++k) {
      DistractorSpec spec;
      const std::string& kind = kind_list[static_cast<size_t>(k) % kind_list.size()];
      spec.kind =
          static_cast<DistractorKind>(std::find(kinds.begin(), kinds.end(), kind) - kinds.begin());
      spec.color = color_list[static_cast<size_t>(k) % color_list.size()];
      spec.size_m = rng.Uniform(size_range.x(), size_range.y());
      spec.aspect = spec.kind == DistractorKind::kStripe ? std::min(aspect, 0.1) : aspect;
      spec.yaw_rad = rng.Uniform(-kPi, kPi);
      for (int attempt = 0; attempt < 1000; ++attempt) {
        spec.position = Eigen::Vector2d(rng.Uniform(lo.x(), hi.x()), rng.Uniform(lo.y(), hi.y()));
        if (Contains(s->boundary, spec.position)) break;
      }
      s->distractors.push_back(spec);
    }
  }

  void ReadEnvironment(const YAML::Node& n, Scenario* s) {
    if (!n) return;
    if (!r_.Map(n, "environment", {"wind"})) return;
    if (n["wind"]) r_.Options(n["wind"], "environment.wind", &s->wind);
  }

  // Clear of the arena boundary, drop zone, obstacles, agent starts and other objects?
  bool PlacementOk(const Scenario& s, const Eigen::Vector2d& p, double radius, double margin,
                   double min_separation) const {
    if (!Contains(s.boundary, p) || DistanceToBoundary(s.boundary, p) < radius + margin) {
      return false;
    }
    const Eigen::Vector2d dz = (p - s.drop_zone.center).cwiseAbs() - 0.5 * s.drop_zone.size;
    if (dz.cwiseMax(0.0).norm() < 2.0) return false;
    const Obstacles obstacles(s.boxes, s.cylinders);
    if (obstacles.Distance(Eigen::Vector3d(p.x(), p.y(), 0.05)) < radius + 0.5) return false;
    for (const auto& a : s.agents) {
      if ((a.start.head<2>() - p).norm() < 2.0) return false;
    }
    for (const auto& o : s.objects) {
      if ((o.position - p).norm() < min_separation + 0.5 * (o.diameter_m) + radius) return false;
    }
    return true;
  }

  void ReadObjects(const YAML::Node& n, Scenario* s) {
    if (!n.IsSequence()) {
      r_.Error(n, "objects", "got " + Show(n) + ", expected a list of objects (may be empty: [])");
      return;
    }
    if (s->boundary.size() < 3) return;  // reported already
    std::vector<std::pair<size_t, RandomObjects>> randoms;
    for (size_t i = 0; i < n.size(); ++i) {
      const std::string path = Index("objects", i);
      const YAML::Node o = n[i];
      if (o.IsMap() && o["random"]) {
        if (!r_.Map(o, path, {"random"})) continue;
        const std::string rp = Child(path, "random");
        const YAML::Node rn = o["random"];
        if (!r_.Map(rn, rp,
                    {"count", "kind", "colors", "diameter_m", "thickness_m", "mass_kg", "speed_mps",
                     "min_separation_m", "margin_m"},
                    {"count", "colors"})) {
          continue;
        }
        RandomObjects ro;
        bool ok = r_.Int(rn["count"], Child(rp, "count"), &ro.count, 0, 1000);
        ok &= ReadObjectFields(r_, rn, rp, &ro.base, false);
        const YAML::Node colors = rn["colors"];
        if (!colors.IsSequence() || colors.size() == 0) {
          r_.Error(
              colors, Child(rp, "colors"),
              "got " + Show(colors) + ", expected a non-empty list of: " + Join(KnownColors()));
          ok = false;
        } else {
          for (size_t k = 0; k < colors.size(); ++k) {
            std::string c;
            if (r_.Choice(colors[k], Index(Child(rp, "colors"), k), KnownColors(), &c)) {
              ro.colors.push_back(c);
            } else {
              ok = false;
            }
          }
        }
        if (rn["min_separation_m"]) {
          ok &= r_.Double(rn["min_separation_m"], Child(rp, "min_separation_m"),
                          &ro.min_separation_m, 0.0, 100.0);
        }
        if (rn["margin_m"]) {
          ok &= r_.Double(rn["margin_m"], Child(rp, "margin_m"), &ro.margin_m, 0.0, 100.0);
        }
        if (ok) randoms.emplace_back(i, ro);
        continue;
      }
      if (!r_.Map(o, path,
                  {"kind", "color", "diameter_m", "thickness_m", "mass_kg", "position", "speed_mps",
                   "heading_rad"},
                  {"kind", "color", "position"})) {
        continue;
      }
      ObjectSpec spec;
      if (!ReadObjectFields(r_, o, path, &spec, true)) continue;
      const double radius = 0.5 * spec.diameter_m;
      if (!Contains(s->boundary, spec.position) ||
          DistanceToBoundary(s->boundary, spec.position) < radius) {
        r_.Error(o["position"], Child(path, "position"),
                 "[" + Num(spec.position.x()) + ", " + Num(spec.position.y()) +
                     "] is outside arena.boundary, expected a point at least diameter_m / 2 "
                     "inside it");
        continue;
      }
      s->objects.push_back(spec);
    }
    // Random objects after the explicit ones, so they avoid them.
    common::Rng rng(common::DeriveSeed(s->seed, "scenario/random_objects"));
    Eigen::Vector2d lo, hi;
    Bounds(s->boundary, &lo, &hi);
    for (const auto& [index, ro] : randoms) {
      const double radius = 0.5 * ro.base.diameter_m;
      for (int64_t k = 0; k < ro.count; ++k) {
        bool placed = false;
        for (int attempt = 0; attempt < 20000 && !placed; ++attempt) {
          const Eigen::Vector2d p(rng.Uniform(lo.x(), hi.x()), rng.Uniform(lo.y(), hi.y()));
          if (!PlacementOk(*s, p, radius, ro.margin_m, ro.min_separation_m)) continue;
          ObjectSpec spec = ro.base;
          spec.position = p;
          spec.color = ro.colors[static_cast<size_t>(k) % ro.colors.size()];
          spec.heading_rad = rng.Uniform(-kPi, kPi);
          s->objects.push_back(spec);
          placed = true;
        }
        if (!placed) {
          r_.Error(n[index]["random"]["count"], Index("objects", index) + ".random.count",
                   "could place only " + std::to_string(k) + " of " + std::to_string(ro.count) +
                       " objects, expected fewer objects or a smaller min_separation_m/margin_m");
          break;
        }
      }
    }
  }

  void ReadEvents(const YAML::Node& n, Scenario* s) {
    if (!n) return;
    if (!n.IsSequence()) {
      r_.Error(n, "events", "got " + Show(n) + ", expected a list of events");
      return;
    }
    for (size_t i = 0; i < n.size(); ++i) {
      const std::string path = Index("events", i);
      const YAML::Node e = n[i];
      if (!r_.Map(e, path,
                  {"t_s", "agent", "gps_mode", "gps_jump_m", "vio_outage_s", "vio_divergence_s",
                   "kill", "freeze_s", "gripper_failure", "link_loss", "duration_s",
                   "operator_command", "faulty_member", "intruder"},
                  {"t_s"})) {
        continue;
      }
      ScenarioEvent ev;
      bool ok = r_.Double(e["t_s"], Child(path, "t_s"), &ev.t_s, 0.0, 1e6);
      std::string agent;
      if (!e["agent"] && (e["operator_command"] || e["faulty_member"])) {
        ev.agent = -1;  // every agent (a command), none (a faulty member without a target)
      } else if (!e["agent"]) {
        r_.Error(e, Child(path, "agent"), "missing, expected the id of the agent it happens to");
        ok = false;
      } else if (r_.String(e["agent"], Child(path, "agent"), &agent)) {
        ev.agent = s->AgentIndex(agent);
        if (ev.agent < 0) {
          std::vector<std::string> ids;
          for (const auto& a : s->agents) ids.push_back(a.id);
          r_.Error(e["agent"], Child(path, "agent"),
                   "unknown agent '" + agent + "', expected one of: " + Join(ids));
          ok = false;
        }
      } else {
        ok = false;
      }
      const int kinds = (e["gps_mode"] ? 1 : 0) + (e["gps_jump_m"] ? 1 : 0) +
                        (e["vio_outage_s"] ? 1 : 0) + (e["vio_divergence_s"] ? 1 : 0) +
                        (e["kill"] ? 1 : 0) + (e["freeze_s"] ? 1 : 0) +
                        (e["gripper_failure"] ? 1 : 0) + (e["link_loss"] ? 1 : 0) +
                        (e["operator_command"] ? 1 : 0) + (e["faulty_member"] ? 1 : 0) +
                        (e["intruder"] ? 1 : 0);
      if (kinds != 1) {
        r_.Error(e, path,
                 "has " + std::to_string(kinds) +
                     " fault keys, expected exactly one of: gps_mode, gps_jump_m, "
                     "vio_outage_s, vio_divergence_s, kill, freeze_s, gripper_failure, "
                     "link_loss, operator_command, faulty_member, intruder");
        continue;
      }
      if (e["duration_s"]) {
        ok &= r_.Double(e["duration_s"], Child(path, "duration_s"), &ev.duration_s, 0.0, 1e6);
      }
      if (e["gps_mode"]) {
        ev.type = ScenarioEvent::Type::kGpsMode;
        std::string mode;
        if (r_.Choice(e["gps_mode"], Child(path, "gps_mode"), {"none", "single", "float", "fix"},
                      &mode)) {
          ev.gps_mode = mode == "none"     ? GpsFixMode::kNoFix
                        : mode == "single" ? GpsFixMode::kSingle
                        : mode == "float"  ? GpsFixMode::kFloat
                                           : GpsFixMode::kFix;
        } else {
          ok = false;
        }
      } else if (e["gps_jump_m"]) {
        ev.type = ScenarioEvent::Type::kGpsJump;
        ok &= r_.Vec<3>(e["gps_jump_m"], Child(path, "gps_jump_m"), &ev.gps_jump_m, -1000, 1000);
        if (!e["duration_s"]) {
          r_.Error(e, Child(path, "duration_s"), "missing, expected how long the jump lasts [s]");
          ok = false;
        }
      } else if (e["kill"] || e["gripper_failure"]) {
        const char* key = e["kill"] ? "kill" : "gripper_failure";
        ev.type = e["kill"] ? ScenarioEvent::Type::kKill : ScenarioEvent::Type::kGripperFailure;
        std::string yes;
        ok &= r_.Choice(e[key], Child(path, key), {"true"}, &yes);
        if (ev.type == ScenarioEvent::Type::kKill && e["duration_s"]) {
          r_.Error(e["duration_s"], Child(path, "duration_s"),
                   "got a duration, expected none: a kill is for good (use freeze_s for a stack that comes back)");
          ok = false;
        }
      } else if (e["link_loss"]) {
        ev.type = ScenarioEvent::Type::kLinkLoss;
        ok &= r_.Double(e["link_loss"], Child(path, "link_loss"), &ev.link_loss, 1e-6, 1.0);
        if (!e["duration_s"] || !(ev.duration_s > 0.0)) {
          r_.Error(e["duration_s"] ? e["duration_s"] : e, Child(path, "duration_s"),
                   std::string(e["duration_s"] ? "got 0" : "missing") +
                       ", expected how long the link is lossy [s] (> 0)");
          ok = false;
        }
      } else if (e["operator_command"]) {
        ev.type = ScenarioEvent::Type::kOperatorCommand;
        std::string name;
        static const char* names[] = {"start", "pause", "resume", "return_and_land", "land"};
        if (r_.Choice(e["operator_command"], Child(path, "operator_command"),
                      {names[0], names[1], names[2], names[3], names[4]}, &name)) {
          for (uint8_t k = 0; k < 5; ++k) {
            if (name == names[k]) ev.command = static_cast<uint8_t>(k + 1);
          }
        } else {
          ok = false;
        }
        if (e["duration_s"]) {
          r_.Error(e["duration_s"], Child(path, "duration_s"),
                   "got a duration, expected none: a command is an instant");
          ok = false;
        }
      } else if (e["faulty_member"]) {
        ev.type = ScenarioEvent::Type::kFaultyMember;
        std::string name;
        static const char* names[] = {"claim_all", "parked_over_drop", "nan_odometry", "long_agent_id",
                                      "track_flood"};
        if (r_.Choice(e["faulty_member"], Child(path, "faulty_member"),
                      {names[0], names[1], names[2], names[3], names[4]}, &name)) {
          for (int k = 0; k < 5; ++k) {
            if (name == names[k]) ev.faulty = static_cast<ScenarioEvent::Faulty>(k);
          }
          const bool targeted = ev.faulty == ScenarioEvent::Faulty::kNanOdometry ||
                                ev.faulty == ScenarioEvent::Faulty::kTrackFlood;
          if (targeted && !e["agent"]) {
            r_.Error(e, Child(path, "agent"), "missing, expected the id of the agent whose topic " + name + " writes to");
            ok = false;
          } else if (!targeted && e["agent"]) {
            r_.Error(e["agent"], Child(path, "agent"), "got an agent, expected none: " + name + " writes team topics");
            ok = false;
          }
        } else {
          ok = false;
        }
      } else if (e["intruder"]) {
        ev.type = ScenarioEvent::Type::kIntruder;
        std::string name;
        static const char* names[] = {"no_certificate", "foreign_certificate", "other_agent",
                                      "forged_permissions"};
        if (r_.Choice(e["intruder"], Child(path, "intruder"), {names[0], names[1], names[2], names[3]},
                      &name)) {
          for (int k = 0; k < 4; ++k) {
            if (name == names[k]) ev.intruder = static_cast<ScenarioEvent::Intruder>(k);
          }
          const bool borrows = ev.intruder == ScenarioEvent::Intruder::kOtherAgent ||
                               ev.intruder == ScenarioEvent::Intruder::kForgedPermissions;
          if (borrows && s->agents.size() < 2) {
            r_.Error(e["intruder"], Child(path, "intruder"),
                     name + " borrows another agent's identity: expected a scenario with at least 2 agents");
            ok = false;
          }
        } else {
          ok = false;
        }
      } else if (e["freeze_s"]) {
        ev.type = ScenarioEvent::Type::kFreeze;
        ok &= r_.Double(e["freeze_s"], Child(path, "freeze_s"), &ev.duration_s, 0.01, 1e6);
      } else if (e["vio_divergence_s"]) {
        ev.type = ScenarioEvent::Type::kVioDivergence;
        ok &= r_.Double(e["vio_divergence_s"], Child(path, "vio_divergence_s"), &ev.duration_s, 0.0,
                        1e6);
      } else {
        ev.type = ScenarioEvent::Type::kVioOutage;
        ok &= r_.Double(e["vio_outage_s"], Child(path, "vio_outage_s"), &ev.duration_s, 0.0, 1e6);
      }
      if (ok) s->events.push_back(ev);
    }
    std::stable_sort(s->events.begin(), s->events.end(),
                     [](const ScenarioEvent& a, const ScenarioEvent& b) { return a.t_s < b.t_s; });
  }

  Reader r_;
};

ScenarioLoadResult LoadNode(const YAML::Node& root, const std::string& source,
                            std::optional<uint64_t> seed_override) {
  ScenarioLoadResult result;
  Scenario s;
  s.source_file = source;
  Loader loader(source, &result.errors);
  if (loader.Load(root, seed_override, &s) && result.errors.empty()) result.scenario = s;
  return result;
}

}  // namespace

std::string CameraMountOptions::Validate() const {
  internal::Checker c;
  c.Finite("p_BC_m", p_BC_m);
  c.Condition(p_BC_m.allFinite() && p_BC_m.norm() <= 5.0, "p_BC_m", p_BC_m.norm(),
              "a position within 5 m of the centre of mass");
  c.Condition(rpy_offset_rad.allFinite() && rpy_offset_rad.cwiseAbs().maxCoeff() <= kPi,
              "rpy_offset_rad", rpy_offset_rad.norm(), "three angles in [-pi, pi]");
  return c.str();
}

Eigen::Isometry3d CameraMountOptions::T_BC() const {
  Eigen::Matrix3d r_nadir;
  // Columns: optical x = -y_B (image right = body right), y = -x_B (image down = body back),
  // z = -z_B (looking down).
  r_nadir << 0.0, -1.0, 0.0,  //
      -1.0, 0.0, 0.0,         //
      0.0, 0.0, -1.0;
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = r_nadir * QuaternionFromRollPitchYaw(rpy_offset_rad.x(), rpy_offset_rad.y(),
                                                    rpy_offset_rad.z())
                             .toRotationMatrix();
  t.translation() = p_BC_m;
  return t;
}

int Scenario::AgentIndex(const std::string& id) const {
  for (size_t i = 0; i < agents.size(); ++i) {
    if (agents[i].id == id) return static_cast<int>(i);
  }
  return -1;
}

std::string ScenarioLoadResult::ErrorText() const {
  std::string out;
  for (const auto& e : errors) out += e + "\n";
  return out;
}

ScenarioLoadResult LoadScenarioString(const std::string& yaml, const std::string& source_name,
                                      std::optional<uint64_t> seed_override) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::ParserException& e) {
    ScenarioLoadResult result;
    result.errors.push_back(source_name + ":" + std::to_string(e.mark.line + 1) +
                            ": YAML syntax error: " + e.msg + ", expected valid YAML");
    return result;
  }
  return LoadNode(root, source_name, seed_override);
}

ScenarioLoadResult LoadScenarioFile(const std::string& path,
                                    std::optional<uint64_t> seed_override) {
  std::ifstream in(path);
  if (!in) {
    ScenarioLoadResult result;
    result.errors.push_back(path + ": cannot open file, expected a readable scenario YAML file");
    return result;
  }
  std::stringstream buffer;
  buffer << in.rdbuf();
  return LoadScenarioString(buffer.str(), path, seed_override);
}

}  // namespace magpie::sim
