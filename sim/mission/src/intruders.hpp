// The scenario's `intruder` events (docs/scenarios.md, docs/security.md): each a participant on
// the team's domain that is not a team member, or abuses a member's keys, and tries, from t_s for
// duration_s, to read its target agent's camera and to command it:
//   reads  rt/<target>/camera/image_raw
//   writes rt/swarm/agent_state saying it is <target> (10 Hz), rt/<target>/attitude_thrust_command
//          (level, zero thrust: the vehicle would fall, 100 Hz), rt/<target>/gripper/pulse
//          (release, 5 Hz)
// Kinds (ScenarioEvent::Intruder):
//   no_certificate       no DDS Security at all
//   foreign_certificate  a complete enclave of another team's keystore (other CAs)
//   other_agent          another agent's genuine enclave: its own permissions refuse the
//                        target's topics locally; its AgentState for the target is what the
//                        key-level check has to stop
//   forged_permissions   another agent's genuine identity with a grant for everything, signed by a
//                        permissions CA of the intruder's own making (a modified stack would skip
//                        the local check; the remote one must not)
// What an intruder achieved is counted on its side (samples read, readers its writers matched).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "magpie/sim/mission_runner.hpp"
#include "magpie/sim/scenario.hpp"

namespace magpie::runtime {
class Context;
class Executor;
}  // namespace magpie::runtime

namespace magpie::sim {

class World;

class Intruders {
 public:
  // One participant per intruder event of `world`'s scenario. `team_keystore`: the team's
  // keystore when the run is secure (empty: it is not; only no_certificate is possible then).
  // Keystores the intruders need are made under `work_dir` with `make_keystore` (the script).
  // Throws std::runtime_error naming the event if one cannot be set up.
  Intruders(const World& world, int domain, const std::string& qos_file, const std::string& profile,
            const std::string& team_keystore, const std::string& work_dir,
            const std::string& make_keystore, runtime::Executor& executor);
  ~Intruders();
  // Tries what each active intruder tries at `now_ns` (simulated).
  void Step(int64_t now_ns);
  size_t size() const { return members_.size(); }
  // Their participants (the runner waits for their matching where it can happen).
  std::vector<runtime::Context*> contexts() const;
  std::vector<IntruderReport> Reports() const;

 private:
  struct Member;
  const World& world_;
  std::vector<std::unique_ptr<Member>> members_;
};

}  // namespace magpie::sim
