#include "magpie/bridge/bridge_component.hpp"

#include "magpie/runtime/context.hpp"

namespace magpie::bridge {
using runtime::CallbackReturn;

bool ArenaFromParameters(const std::vector<double>& boundary, const std::vector<double>& drop,
                         const std::vector<double>& drop_size, ArenaInfo* arena, std::string* error) {
  if (!boundary.empty() && (boundary.size() < 6 || boundary.size() % 2 != 0)) {
    *error = "arena_boundary_m: got " + std::to_string(boundary.size()) +
             " numbers, expected x, y pairs of at least 3 vertices (or none)";
    return false;
  }
  if (!drop.empty() && drop.size() != 3) {
    *error = "drop_zone_m: got " + std::to_string(drop.size()) + " numbers, expected x, y, top z";
    return false;
  }
  if (drop_size.size() != 2 || !(drop_size[0] > 0) || !(drop_size[1] > 0)) {
    *error = "drop_size_m: expected two sizes > 0 m (x, y)";
    return false;
  }
  arena->boundary.clear();
  for (size_t i = 0; i + 1 < boundary.size(); i += 2) {
    arena->boundary.emplace_back(boundary[i], boundary[i + 1]);
  }
  if (!drop.empty()) {
    arena->drop_center = Eigen::Vector3d(drop[0], drop[1], drop[2]);
    arena->drop_size = Eigen::Vector2d(drop_size[0], drop_size[1]);
  }
  return true;
}

CallbackReturn BridgeComponent::OnConfigure() {
  BridgeOptions o;
  o.server.host = DeclareParameter<std::string>(
      "host", "0.0.0.0", {"address the WebSocket and the page listen on", "", {}, {}, {}});
  o.server.port = static_cast<uint16_t>(DeclareParameter<int64_t>(
      "port", 8765, {"TCP port of the Foxglove WebSocket and the operator page (0: any free)", "", 0, 65535, {}}));
  o.server.client_queue_bytes = static_cast<size_t>(
      DeclareParameter<double>("client_queue_mb", 32.0,
                               {"per-client send queue bound (oldest frames dropped beyond)", "MB", 0.1, 4096.0, {}}) * 1e6);
  o.topics.include = DeclareParameter<std::vector<std::string>>(
      "topics", {}, {"regexes over full topic names (rt/...) offered as channels; empty: every topic", "", {}, {}, {}});
  o.topics.exclude = DeclareParameter<std::string>("exclude", "", {"regex of topics not offered", "", {}, {}, {}});
  o.issuer = DeclareParameter<std::string>(
      "issuer", "operator", {"MissionCommand.issuer of the commands clients send", "", {}, {}, {}});
  o.view_rate_hz = DeclareParameter<double>(
      "view_rate_hz", 5.0, {"rate of /magpie/operator and /magpie/scene", "Hz", 0.1, 100.0, {}});
  const auto boundary = DeclareParameter<std::vector<double>>(
      "arena_boundary_m", {}, {"arena polygon x0, y0, x1, y1, ... (ENU) for the map; empty: none", "m", {}, {}, {}});
  const auto drop = DeclareParameter<std::vector<double>>(
      "drop_zone_m", {}, {"drop box centre x, y and top z (ENU); empty: none", "m", {}, {}, {}});
  const auto drop_size = DeclareParameter<std::vector<double>>(
      "drop_size_m", {3.0, 3.0}, {"drop box size x, y", "m", {}, {}, {}});
  std::string error;
  if (!ArenaFromParameters(boundary, drop, drop_size, &o.arena, &error)) {
    throw runtime::ParameterError(error);
  }
  const runtime::Clock* c = &clock();
  o.clock = [c] { return c->NowNs(); };
  o.domain_id = context().options().domain_id;
  o.qos_file = context().options().qos_file;
  o.participant_profile = context().options().participant_profile;
  o.security = context().options().security;  // the container's enclave (a ground station's: ground)
  bridge_ = Bridge::Create(o, &error);
  if (!bridge_) throw runtime::ParameterError(error);
  options_ = o;
  return CallbackReturn::kSuccess;
}

CallbackReturn BridgeComponent::OnActivate() {
  std::string error;
  if (!bridge_) bridge_ = Bridge::Create(options_, &error);
  if (!bridge_ || !bridge_->Start(&error)) {
    log().Error() << error;
    return CallbackReturn::kFailure;
  }
  log().Info() << "Foxglove WebSocket on ws://" << options_.server.host << ":" << bridge_->port()
               << "/, operator page on http://" << options_.server.host << ":" << bridge_->port() << "/";
  return CallbackReturn::kSuccess;
}

CallbackReturn BridgeComponent::OnDeactivate() {
  if (bridge_) {
    const BridgeStats s = bridge_->stats();
    log().Info() << "bridge: " << s.channels << " channels, " << s.forwarded << " samples forwarded, "
                 << s.server.dropped << " dropped for slow clients, " << s.commands_sent
                 << " commands sent, " << s.commands_rejected << " rejected";
    bridge_.reset();  // a new one (a free port again) on the next activation
  }
  return CallbackReturn::kSuccess;
}

CallbackReturn BridgeComponent::OnCleanup() {
  bridge_.reset();
  return CallbackReturn::kSuccess;
}

}  // namespace magpie::bridge
