// The scenario's `faulty_member` events (docs/scenarios.md): each an extra participant on the
// team's domain, on the mission's lockstep executor, sending what a faulty or malicious team
// member would. An adversary may know anything, so it reads the simulated truth (object
// positions, the drop box); nothing of ours reads what it knows.
//   claim_all          a fake agent per object, 14 m above it, claiming it at distance 0
//   parked_over_drop   a fake agent hovering at release height over the drop box centre
//   nan_odometry       NaN odometry on the target agent's rt/<id>/odometry, 100 Hz
//   long_agent_id      an AgentState whose agent_id has 400 characters, 10 Hz
//   track_flood        100 000 tracks (the IDL allows 64) on the target's rt/<id>/object_tracks, 1 Hz
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "magpie/sim/scenario.hpp"

namespace magpie::runtime {
class Context;
class Executor;
}  // namespace magpie::runtime

namespace magpie::sim {

class World;

class FaultyMembers {
 public:
  // One participant per event of `world`'s scenario (none: nothing is created). Throws
  // std::runtime_error if a participant cannot be created.
  FaultyMembers(const World& world, int domain, const std::string& qos_file, const std::string& profile,
                runtime::Executor& executor);
  ~FaultyMembers();
  // Sends what each active member sends at `now_ns` (simulated), at its own rate.
  void Step(int64_t now_ns);
  size_t size() const { return members_.size(); }
  // Their participants (the runner waits for their matching where it can happen).
  std::vector<runtime::Context*> contexts() const;
  uint64_t samples_sent() const { return sent_; }

 private:
  struct Member;
  const World& world_;
  std::vector<std::unique_ptr<Member>> members_;
  uint64_t sent_ = 0;
};

}  // namespace magpie::sim
