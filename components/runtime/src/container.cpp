#include "magpie/runtime/container.hpp"

#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <cstdlib>
#include <filesystem>
#include <regex>
#include <set>
#include <sstream>

#include "magpie/runtime/component.hpp"
#include "magpie/runtime/executor.hpp"
#include "magpie/runtime/plugin.hpp"
#include "rosgraph_msgs/msg/clock.hpp"

namespace magpie::runtime {
namespace fs = std::filesystem;

namespace {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

std::string Where(const std::string& file, const YAML::Node& node, const std::string& key) {
  std::ostringstream s;
  s << file;
  if (node.IsDefined() && node.Mark().line >= 0) s << ":" << node.Mark().line + 1;
  s << ": " << key;
  return s.str();
}

std::string Describe(const YAML::Node& node) {
  if (!node.IsDefined() || node.IsNull()) return "nothing";
  if (node.IsScalar()) return "'" + node.Scalar() + "'";
  if (node.IsSequence()) return "a list";
  return "a map";
}

[[noreturn]] void Fail(const std::string& file, const YAML::Node& node, const std::string& key,
                       const std::string& expected) {
  throw ConfigError(Where(file, node, key) + ": expected " + expected + ", got " + Describe(node));
}

std::string Scalar(const std::string& file, const YAML::Node& node, const std::string& key,
                   const std::string& expected) {
  if (!node.IsScalar()) Fail(file, node, key, expected);
  return node.Scalar();
}

bool Bool(const std::string& file, const YAML::Node& node, const std::string& key) {
  const std::string v = Scalar(file, node, key, "true or false");
  if (v == "true") return true;
  if (v == "false") return false;
  Fail(file, node, key, "true or false");
}

GivenValue ToGiven(const std::string& file, const YAML::Node& node, const std::string& key) {
  GivenValue g;
  g.origin = Where(file, node, key);
  if (node.IsScalar()) {
    g.scalar = node.Scalar();
  } else if (node.IsSequence()) {
    g.is_sequence = true;
    for (const auto& e : node) {
      if (!e.IsScalar()) Fail(file, e, key + "[]", "a scalar list element");
      g.sequence.push_back(e.Scalar());
    }
  } else {
    Fail(file, node, key, "a scalar or a list of scalars");
  }
  return g;
}

double Number(const std::string& file, const YAML::Node& node, const std::string& key,
              const std::string& expected, double lo, double hi) {
  const std::string v = Scalar(file, node, key, expected);
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !(d >= lo && d <= hi)) Fail(file, node, key, expected);
  return d;
}

// Every map of the file, at any depth, with each key once: with two equal keys a YAML reader
// silently takes one of them (yaml-cpp's lookup the first), so a parameter given twice would be
// half ignored without a word.
void RejectDuplicateKeys(const std::string& file, const YAML::Node& node, const std::string& path) {
  if (node.IsMap()) {
    std::set<std::string> seen;
    for (const auto& kv : node) {
      const std::string key = kv.first.Scalar();
      const std::string child = path.empty() ? key : path + "." + key;
      if (!seen.insert(key).second) {
        throw ConfigError(Where(file, kv.first, child) + ": duplicate key; expected each key once");
      }
      RejectDuplicateKeys(file, kv.second, child);
    }
  } else if (node.IsSequence()) {
    for (size_t i = 0; i < node.size(); ++i) {
      RejectDuplicateKeys(file, node[i], path + "[" + std::to_string(i) + "]");
    }
  }
}

void CheckKeys(const std::string& file, const YAML::Node& map, const std::string& key,
               const std::set<std::string>& allowed, const std::string& listed) {
  if (!map.IsMap()) Fail(file, map, key, "a map of " + listed);
  for (const auto& kv : map) {
    if (!allowed.count(kv.first.Scalar())) {
      throw ConfigError(Where(file, kv.first, key + "." + kv.first.Scalar()) +
                        ": unknown key; expected one of " + listed);
    }
  }
}

// link_emulation: {loss, latency_ms, retry_ms, seed, topics, outages: [{agent, start_s, end_s,
// loss}]} (docs/qos.md, "WiFi emulation"); keys given override an included file's.
void ReadLinkEmulation(const std::string& file, const YAML::Node& n, LinkEmulationOptions* link) {
  CheckKeys(file, n, "link_emulation", {"loss", "latency_ms", "retry_ms", "seed", "topics", "outages"},
            "loss, latency_ms, retry_ms, seed, topics, outages");
  if (auto v = n["loss"]) {
    link->loss = Number(file, v, "link_emulation.loss", "a probability in [0, 1]", 0.0, 1.0);
  }
  if (auto v = n["latency_ms"]) {
    link->latency_ms =
        Number(file, v, "link_emulation.latency_ms", "a delay in [0, 60000] ms", 0.0, 60000.0);
  }
  if (auto v = n["retry_ms"]) {
    link->retry_ms =
        Number(file, v, "link_emulation.retry_ms", "a period in (0, 60000] ms", 1e-3, 60000.0);
  }
  if (auto v = n["seed"]) {
    const std::string s = Scalar(file, v, "link_emulation.seed", "a non-negative integer");
    char* end = nullptr;
    const unsigned long long seed = std::strtoull(s.c_str(), &end, 10);
    if (s.empty() || s[0] == '-' || *end != '\0') {
      Fail(file, v, "link_emulation.seed", "a non-negative integer");
    }
    link->seed = seed;
  }
  if (auto v = n["topics"]) {
    link->topics = Scalar(file, v, "link_emulation.topics", "a regular expression over topic names");
    try {
      std::regex check(link->topics);
    } catch (const std::regex_error&) {
      Fail(file, v, "link_emulation.topics", "a valid regular expression over topic names");
    }
  }
  if (auto v = n["outages"]) {
    if (!v.IsSequence()) Fail(file, v, "link_emulation.outages", "a list of outages");
    link->outages.clear();
    for (size_t i = 0; i < v.size(); ++i) {
      const YAML::Node u = v[i];
      const std::string key = "link_emulation.outages[" + std::to_string(i) + "]";
      CheckKeys(file, u, key, {"agent", "start_s", "end_s", "loss"}, "agent, start_s, end_s, loss");
      LinkOutage o;
      o.agent = Scalar(file, u["agent"], key + ".agent", "an agent id");
      o.start_s = Number(file, u["start_s"], key + ".start_s", "a time >= 0 s", 0.0, 1e9);
      o.end_s = Number(file, u["end_s"], key + ".end_s", "a time after start_s [s]", 0.0, 1e9);
      if (!(o.end_s > o.start_s)) Fail(file, u["end_s"], key + ".end_s", "a time after start_s [s]");
      if (u["loss"]) o.loss = Number(file, u["loss"], key + ".loss", "a probability in [0, 1]", 0.0, 1.0);
      link->outages.push_back(o);
    }
  }
}

void LoadInto(const std::string& path, ContainerConfig* config, std::set<std::string>* visiting) {
  const std::string canonical = fs::weakly_canonical(path).string();
  if (visiting->count(canonical)) throw ConfigError(path + ": include: cycle through this file");
  visiting->insert(canonical);
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw ConfigError(path + ": cannot read the file");
  } catch (const YAML::ParserException& e) {
    throw ConfigError(path + ":" + std::to_string(e.mark.line + 1) + ":" +
                      std::to_string(e.mark.column + 1) + ": malformed YAML: " + e.msg);
  }
  if (!root.IsMap()) Fail(path, root, "(top level)", "a map of container settings");
  RejectDuplicateKeys(path, root, "");
  const fs::path dir = fs::path(canonical).parent_path();
  auto resolve = [&dir](const std::string& p) {
    return fs::path(p).is_absolute() ? p : (dir / p).lexically_normal().string();
  };
  static const std::set<std::string> kKeys = {
      "include", "agent_id",    "domain_id",   "qos_profiles", "participant_profile",
      "clock",   "log_level",   "plugin_path", "components", "link_emulation", "security",
      "intra_process"};
  for (const auto& kv : root) {
    const std::string key = kv.first.Scalar();
    if (!kKeys.count(key)) {
      throw ConfigError(Where(path, kv.first, key) +
                        ": unknown key; expected one of include, agent_id, domain_id, "
                        "qos_profiles, participant_profile, clock, log_level, plugin_path, "
                        "components, link_emulation, security, intra_process");
    }
  }
  if (root["include"]) {
    LoadInto(resolve(Scalar(path, root["include"], "include", "a file name")), config, visiting);
  }
  config->file = path;
  if (auto n = root["agent_id"]) {
    config->agent_id = Scalar(path, n, "agent_id", "an agent id");
    static const std::regex id("[A-Za-z][A-Za-z0-9_]*");
    if (!std::regex_match(config->agent_id, id)) {
      Fail(path, n, "agent_id", "an id matching [A-Za-z][A-Za-z0-9_]* (it names topics)");
    }
  }
  if (auto n = root["domain_id"]) {
    const std::string v = Scalar(path, n, "domain_id", "an integer in [0, 232]");
    char* end = nullptr;
    const long d = std::strtol(v.c_str(), &end, 10);
    if (v.empty() || *end != '\0' || d < 0 || d > 232) {
      Fail(path, n, "domain_id", "an integer in [0, 232]");
    }
    config->domain_id = static_cast<int>(d);
  }
  if (auto n = root["qos_profiles"]) {
    config->qos_profiles = resolve(Scalar(path, n, "qos_profiles", "a QoS XML file name"));
  }
  if (auto n = root["participant_profile"]) {
    config->participant_profile =
        Scalar(path, n, "participant_profile", "a participant profile name of the QoS XML");
  }
  if (auto n = root["clock"]) {
    config->clock = Scalar(path, n, "clock", "wall or sim");
    if (config->clock != "wall" && config->clock != "sim") Fail(path, n, "clock", "wall or sim");
  }
  if (auto n = root["log_level"]) {
    config->log_level = Scalar(path, n, "log_level", "debug, info, warn or error");
    LogLevel level;
    if (!ParseLogLevel(config->log_level, &level)) {
      Fail(path, n, "log_level", "debug, info, warn or error");
    }
  }
  if (auto n = root["plugin_path"]) {
    if (!n.IsSequence()) Fail(path, n, "plugin_path", "a list of directories");
    for (const auto& e : n) {
      config->plugin_path.push_back(resolve(Scalar(path, e, "plugin_path[]", "a directory")));
    }
  }
  if (auto n = root["link_emulation"]) ReadLinkEmulation(path, n, &config->link_emulation);
  // security: {keystore: DIR, enclave: NAME} (docs/security.md); the enclave defaults to agent_id.
  if (auto n = root["security"]) {
    CheckKeys(path, n, "security", {"keystore", "enclave"}, "keystore, enclave");
    if (!n["keystore"]) Fail(path, n, "security.keystore", "the keystore directory (bringup/security/make_keystore.sh)");
    config->security.keystore = resolve(Scalar(path, n["keystore"], "security.keystore", "a directory"));
    if (auto e = n["enclave"]) config->security.enclave = Scalar(path, e, "security.enclave", "an enclave name");
  }
  if (auto n = root["intra_process"]) {
    const std::string v = Scalar(path, n, "intra_process", "true or false");
    if (v != "true" && v != "false") Fail(path, n, "intra_process", "true or false");
    config->intra_process = v == "true";
  }
  if (auto n = root["components"]) {
    if (!n.IsMap()) Fail(path, n, "components", "a map of component name -> settings");
    static const std::regex name_pattern("[A-Za-z][A-Za-z0-9_]*");
    for (const auto& kv : n) {
      const std::string name = kv.first.Scalar();
      const std::string key = "components." + name;
      if (!std::regex_match(name, name_pattern)) {
        Fail(path, kv.first, key, "a component name matching [A-Za-z][A-Za-z0-9_]*");
      }
      const YAML::Node& entry = kv.second;
      if (!entry.IsMap() && !entry.IsNull()) Fail(path, entry, key, "a map (plugin, parameters)");
      ComponentConfig* c = nullptr;
      for (auto& existing : config->components) {
        if (existing.name == name) c = &existing;
      }
      if (c == nullptr) {
        config->components.push_back({});
        c = &config->components.back();
        c->name = name;
      }
      c->origin = Where(path, kv.first, key);
      if (entry.IsNull()) continue;
      for (const auto& f : entry) {
        const std::string fk = f.first.Scalar();
        if (fk == "plugin") {
          c->plugin = Scalar(path, f.second, key + ".plugin", "a plugin library name or path");
          if (c->plugin.find('/') != std::string::npos) c->plugin = resolve(c->plugin);
        } else if (fk == "enabled") {
          c->enabled = Bool(path, f.second, key + ".enabled");
        } else if (fk == "parameters") {
          if (!f.second.IsMap() && !f.second.IsNull()) {
            Fail(path, f.second, key + ".parameters", "a map of parameter name -> value");
          }
          if (f.second.IsNull()) continue;
          for (const auto& p : f.second) {
            const std::string pk = p.first.Scalar();
            GivenValue g = ToGiven(path, p.second, key + ".parameters." + pk);
            // Convention: parameters named *_file are paths relative to the YAML that sets them.
            const bool is_file = pk.size() > 5 && pk.compare(pk.size() - 5, 5, "_file") == 0;
            if (is_file && !g.is_sequence && !g.scalar.empty()) g.scalar = resolve(g.scalar);
            c->parameters[pk] = std::move(g);
          }
        } else {
          throw ConfigError(Where(path, f.first, key + "." + fk) +
                            ": unknown key; expected plugin, enabled or parameters");
        }
      }
    }
  }
  visiting->erase(canonical);
}

}  // namespace

std::string ExecutableDir() {
  std::error_code ec;
  fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string() : exe.parent_path().string();
}

bool LoadContainerConfig(const std::string& path, ContainerConfig* config, std::string* error) {
  ContainerConfig result;
  std::set<std::string> visiting;
  try {
    LoadInto(path, &result, &visiting);
    if (result.agent_id.empty()) {
      throw ConfigError(path + ": agent_id: expected an agent id (e.g. mav1), got nothing");
    }
    if (result.qos_profiles.empty()) {
      throw ConfigError(path + ": qos_profiles: expected a QoS XML file name, got nothing");
    }
    for (const auto& c : result.components) {
      if (c.enabled && c.plugin.empty()) {
        throw ConfigError(c.origin + ".plugin: expected a plugin library name, got nothing");
      }
    }
  } catch (const ConfigError& e) {
    if (error) *error = e.what();
    return false;
  } catch (const YAML::Exception& e) {
    if (error) *error = path + ": " + e.what();
    return false;
  }
  result.file = path;
  *config = std::move(result);
  return true;
}

std::string FindPlugin(const std::string& plugin, const std::vector<std::string>& extra_dirs,
                       std::string* error) {
  std::error_code ec;
  if (plugin.find('/') != std::string::npos) return plugin;  // a path: the loader checks it
  std::vector<std::string> dirs = extra_dirs;
  if (const char* env = std::getenv("MAGPIE_PLUGIN_PATH")) {
    std::stringstream ss(env);
    std::string d;
    while (std::getline(ss, d, ':')) {
      if (!d.empty()) dirs.push_back(d);
    }
  }
  const std::string exe_dir = ExecutableDir();
  if (!exe_dir.empty()) dirs.push_back((fs::path(exe_dir) / ".." / "lib").lexically_normal());
  const std::string file = "lib" + plugin + ".so";
  for (const auto& d : dirs) {
    const fs::path candidate = fs::path(d) / file;
    if (fs::is_regular_file(candidate, ec)) return candidate.string();
  }
  if (error) {
    std::string searched;
    for (const auto& d : dirs) searched += (searched.empty() ? "" : ":") + d;
    *error = file + " not found in " + searched;
  }
  return {};
}

std::unique_ptr<Container> Container::Create(const ContainerConfig& config, Executor& executor,
                                             std::string* error) {
  std::unique_ptr<Container> container(new Container(config));
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    container->Shutdown();
    return nullptr;
  };
  LogLevel level;
  if (ParseLogLevel(config.log_level, &level)) SetLogLevel(level);
  ContextOptions options;
  options.agent_id = config.agent_id;
  options.domain_id = config.domain_id;
  options.qos_file = config.qos_profiles;
  options.participant_profile = config.participant_profile;
  options.link = config.link_emulation;
  options.security = config.security;
  options.intra_process = config.intra_process;
  options.intra_group = config.intra_group;
  if (options.security.enabled() && options.security.enclave.empty()) options.security.enclave = config.agent_id;
  std::string context_error;
  container->context_ = Context::Create(options, executor, &context_error);
  if (!container->context_) return fail(config.file + ": " + context_error);

  if (config.clock == "sim") {
    auto* sim_clock = dynamic_cast<SimClock*>(&executor.clock());
    if (sim_clock == nullptr) {
      return fail(config.file + ": clock: 'sim' needs an executor on a SimClock");
    }
    // Follow the simulator's rt/clock (rosgraph_msgs/Clock), as ROS 2's use_sim_time does.
    auto sub = std::make_shared<Subscription<rosgraph_msgs::msg::Clock>>(
        *container->context_, "rt/clock", "sensor", nullptr,
        [sim_clock](const rosgraph_msgs::msg::Clock& c, const MessageInfo&) {
          sim_clock->Set(static_cast<int64_t>(c.clock().sec()) * kNsPerS + c.clock().nanosec());
        });
    container->clock_subscription_ = sub;
  }

  for (const auto& c : config.components) {
    if (!c.enabled) continue;
    std::string e;
    const std::string path = FindPlugin(c.plugin, config.plugin_path, &e);
    if (path.empty()) return fail(c.origin + ".plugin: " + e);
    const ComponentDescriptor* d = LoadComponentPlugin(path, &e);
    if (d == nullptr) return fail(c.origin + ".plugin: " + e);
    Component* instance = d->create();
    container->components_.push_back({c.name, d, instance});
    instance->Bind(*container->context_, c.name, c.parameters);
    if (!instance->Configure(&e)) return fail(c.origin + ": " + e);
    const auto unused = instance->parameters().UnusedOrigins();
    if (!unused.empty()) {
      return fail(unused.front() + ": unknown parameter of " + d->class_name +
                  "; see its README for the parameters it takes");
    }
    for (const auto& line : instance->parameters().Describe()) {
      container->context_->log().Debug() << c.name << ": " << line;
    }
  }
  for (auto& l : container->components_) {
    std::string e;
    if (!l.instance->Activate(&e)) return fail(config.file + ": " + e);
  }
  return container;
}

Component* Container::component(const std::string& name) {
  for (auto& l : components_) {
    if (l.name == name) return l.instance;
  }
  return nullptr;
}

void Container::Shutdown() {
  // Deactivate everyone first (reverse load order) so nobody publishes into a half-torn graph,
  // then clean up, then destroy; the participant goes last.
  for (auto it = components_.rbegin(); it != components_.rend(); ++it) {
    std::string e;
    if (it->instance->state() == LifecycleState::kActive && !it->instance->Deactivate(&e)) {
      context_->log().Warn() << e;
    }
  }
  for (auto it = components_.rbegin(); it != components_.rend(); ++it) {
    std::string e;
    if (it->instance->state() == LifecycleState::kInactive && !it->instance->Cleanup(&e)) {
      context_->log().Warn() << e;
    }
    it->instance->Shutdown();
    it->descriptor->destroy(it->instance);
  }
  components_.clear();
  clock_subscription_.reset();
  if (context_ && context_->options().link.enabled()) {
    const LinkStats& s = context_->link_stats();
    context_->log().Info() << "link emulation: " << s.samples << " samples from other agents, "
                           << s.lost << " lost, " << s.retried << " attempts repeated, "
                           << s.delayed << " delayed";
  }
  context_.reset();
}

bool Container::Pause(std::string* error) {
  for (auto it = components_.rbegin(); it != components_.rend(); ++it) {
    if (it->instance->state() == LifecycleState::kActive && !it->instance->Deactivate(error)) {
      return false;
    }
  }
  return true;
}

bool Container::Resume(std::string* error) {
  for (auto& c : components_) {
    if (c.instance->state() == LifecycleState::kInactive && !c.instance->Activate(error)) {
      return false;
    }
  }
  return true;
}

Container::~Container() { Shutdown(); }

}  // namespace magpie::runtime
