// Operator commands as they arrive from the network (magpie_msgs MissionCommand on
// rt/swarm/mission_command): which ones this agent acts on. Pure logic, no DDS.
//
// A command is for this agent when its target is empty (everyone) or this agent's id. The topic
// is reliable and transient-local, so a sample can arrive twice (a repair, a late joiner's
// history): the same (issuer, sequence, stamp) is acted on once. A command with an empty issuer
// or an unknown code is rejected and counted, never acted on.
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <string>

#include "magpie/mission/types.hpp"

namespace magpie::mission {

struct CommandSample {  // the fields of a MissionCommand
  std::string issuer;
  uint32_t sequence = 0;
  uint8_t code = 0;       // MissionCommand_Constants::COMMAND_* (= Command's values)
  std::string target;     // agent id, empty: every agent
  int64_t stamp_ns = 0;   // when issued
};

struct CommandFilterStats {
  uint64_t accepted = 0;
  uint64_t duplicates = 0;     // the same command again
  uint64_t other_target = 0;   // for another agent
  uint64_t rejected = 0;       // empty issuer or unknown code
};

class CommandFilter {
 public:
  explicit CommandFilter(std::string agent_id) : agent_id_(std::move(agent_id)) {}

  // true and *out filled when this agent acts on `s`; false otherwise (*why says why when it was
  // rejected as invalid, empty for duplicates and other agents' commands).
  bool Accept(const CommandSample& s, OperatorCommand* out, std::string* why);

  const CommandFilterStats& stats() const { return stats_; }

 private:
  static constexpr size_t kRemembered = 64;  // per issuer (more than the topic's history)
  std::string agent_id_;
  std::map<std::string, std::deque<std::pair<uint32_t, int64_t>>> seen_;
  CommandFilterStats stats_;
};

}  // namespace magpie::mission
