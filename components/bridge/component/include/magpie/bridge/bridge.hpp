// The ground station's bridge: joins a DDS domain as its own participant and serves the team on
// a Foxglove WebSocket (protocol foxglove.websocket.v1, magpie_foxglove_server) and the operator
// page on the same port (docs/operator.md).
//
// - Every discovered topic of a known type (idl/) becomes a channel: ROS 2 name ("/mav1/odometry"),
//   encoding cdr, schema ros2idl (the type's IDL and its dependencies), so Foxglove / Lichtblick
//   decode it as they decode ROS 2. A topic is read only while a client subscribes to it (the
//   images of one agent on demand); its samples go to the server as the exact bytes of the wire.
// - The team view (TeamView: AgentState, MissionStatus, object tracks) is read always and sent at
//   `view_rate_hz` as JSON on /magpie/operator (the page) and as a foxglove.SceneUpdate on
//   /magpie/scene (Foxglove's 3D panel).
// - Clients publish operator commands as JSON on /magpie/command; the bridge validates them and
//   publishes magpie_msgs/MissionCommand on rt/swarm/mission_command (issuer `issuer`).
// DDS listener threads only hand bytes to the server's bounded per-client queues: a slow client
// never slows the domain.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "magpie/bridge/team_view.hpp"
#include "magpie/foxglove/server.hpp"
#include "magpie/recording/selection.hpp"
#include "magpie/runtime/security.hpp"

namespace magpie::bridge {

struct BridgeOptions {
  int domain_id = 0;
  std::string qos_file;                          // magpie's QoS XML (profiles), or empty
  std::string participant_profile = "magpie_participant";
  runtime::SecurityOptions security;             // a secure team: keystore and enclave (docs/security.md)
  foxglove::ServerOptions server;                // host, port (0: ephemeral), client queues
  recording::TopicSelection topics;              // DDS topics offered as channels (default all)
  std::string issuer = "operator";               // MissionCommand.issuer of the page's commands
  double view_rate_hz = 5.0;                     // /magpie/operator and /magpie/scene, (0, 100]
  ArenaInfo arena;
  TeamViewOptions view;
  // The team's time (log times, the time capability, the view's ages), ns. Empty: rt/clock once
  // heard (a simulation), else the system clock.
  std::function<int64_t()> clock;
};

struct BridgeStats {
  size_t channels = 0;             // DDS topics advertised
  size_t readers = 0;              // DDS readers open (view topics + subscribed channels)
  uint64_t forwarded = 0;          // samples handed to the server
  uint64_t unknown_types = 0;      // discovered topics of types not in idl/ (not offered)
  uint64_t commands_sent = 0;      // MissionCommands published
  uint64_t commands_rejected = 0;  // bad JSON / fields from clients
  uint64_t view_rejected = 0;      // samples the team view refused (TeamView::rejected)
  foxglove::ServerStats server;
};

class Bridge {
 public:
  // Validates the options; nullptr and *error naming the option.
  static std::unique_ptr<Bridge> Create(const BridgeOptions& options, std::string* error);
  ~Bridge();  // Stop()
  // Starts the server (binds the port) and the participant.
  bool Start(std::string* error);
  void Stop();
  uint16_t port() const;
  BridgeStats stats() const;

 private:
  explicit Bridge(const BridgeOptions& options);
  class Impl;
  BridgeOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace magpie::bridge
