// A container: one participant (one agent), the components its config file lists, loaded as
// plugins, configured, activated; shut down in order. magpie_container is a thin main() around
// it; the in-process mission runs several containers on one executor.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "magpie/runtime/context.hpp"
#include "magpie/runtime/parameters.hpp"

namespace magpie::runtime {

class Component;
class Executor;
struct ComponentDescriptor;

struct ComponentConfig {
  std::string name;       // instance name, unique in the container ("talker")
  std::string plugin;     // library name ("magpie_example_talker") or path to a .so
  bool enabled = true;
  GivenParameters parameters;
  std::string origin;     // "<file>: components.talker"
};

struct ContainerConfig {
  std::string file;                      // the file loaded (for messages)
  std::string agent_id;                  // required, [A-Za-z][A-Za-z0-9_]*
  int domain_id = 0;                     // [0, 232]
  std::string qos_profiles;              // absolute path (relative paths resolve to the file's dir)
  std::string participant_profile = "magpie_participant";  // participant profile of the XML
  std::string clock = "wall";            // "wall" | "sim" (follow rt/clock)
  std::string log_level = "info";        // debug | info | warn | error
  std::vector<std::string> plugin_path;  // extra directories to search for plugins
  std::vector<ComponentConfig> components;  // in load order
  LinkEmulationOptions link_emulation;   // WiFi emulation of team traffic (off by default)
  SecurityOptions security;              // DDS Security (off by default; enclave: agent_id if empty)
  bool intra_process = true;             // direct hand-over between its components (entities.hpp)
  std::string intra_group;               // in-process hosts only (ContextOptions::intra_group)
};

// Reads a container YAML (see docs/architecture.md, "Container configuration"), following
// `include:` (the included file first; this file's keys override, component parameters merge key
// by key). Every problem is reported as one line "<file>: <key>: expected <what>, got <what>" (or
// "<file>:<line>:<col>: malformed YAML: ..."). Returns false with `error` set.
bool LoadContainerConfig(const std::string& path, ContainerConfig* config, std::string* error);

// Directory of the running executable (/proc/self/exe), empty if unknown.
std::string ExecutableDir();

// Directories searched for "lib<plugin>.so": config.plugin_path, $MAGPIE_PLUGIN_PATH (colon
// separated), then <dir of the running executable>/../lib.
std::string FindPlugin(const std::string& plugin, const std::vector<std::string>& extra_dirs,
                       std::string* error);

class Container {
 public:
  // Creates the participant, loads, binds, configures and activates every enabled component.
  // On any failure returns nullptr, with `error` one line naming the file, key and reason; what
  // was already created is shut down in order.
  static std::unique_ptr<Container> Create(const ContainerConfig& config, Executor& executor,
                                           std::string* error);
  ~Container();  // = Shutdown()
  // Deactivates (reverse load order), cleans up, destroys components, then the participant.
  void Shutdown();
  // Deactivates every active component (reverse load order) / activates every inactive one
  // again (load order): the container's callbacks and timers stop and samples arriving
  // meanwhile are dropped (counted), as for a frozen process. State is kept. false with *error
  // naming the component when a transition fails.
  bool Pause(std::string* error);
  bool Resume(std::string* error);

  Context& context() { return *context_; }
  const ContainerConfig& config() const { return config_; }
  size_t size() const { return components_.size(); }
  Component* component(const std::string& name);

 private:
  explicit Container(ContainerConfig config) : config_(std::move(config)) {}
  struct Loaded {
    std::string name;
    const ComponentDescriptor* descriptor = nullptr;
    Component* instance = nullptr;
  };
  ContainerConfig config_;
  std::unique_ptr<Context> context_;
  std::vector<Loaded> components_;
  std::shared_ptr<void> clock_subscription_;
};

}  // namespace magpie::runtime
