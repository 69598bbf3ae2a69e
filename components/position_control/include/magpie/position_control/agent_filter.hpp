// Validation and bookkeeping of other agents' broadcast states (AgentState) before they become
// NMPC obstacles. A sample is dropped (and counted) when it is
//   - stale: older than lifespan_s at the time of use, too far in the future, or not newer than
//     the last sample of the same agent;
//   - invalid: a non-finite field, |p| beyond max_abs_position_m or |v| beyond max_speed_mps;
//   - a jump: further from the last accepted sample than jump_allowance_m + max_speed_mps * dt.
//     A jump is accepted after jump_confirm_samples consecutive samples agree with each other
//     (a real re-localisation rather than one garbage sample).
// Held states also expire after lifespan_s (counted as stale once). At most kMaxAgents are
// tracked at once (a new one beyond is dropped, counted as overflow).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "magpie/position_control/types.hpp"

namespace magpie::control {

struct AgentFilterOptions {
  double lifespan_s = 0.5;            // samples older than this are not used, (0, 10] s
  double max_future_s = 0.1;          // tolerated clock skew into the future, [0, 1] s
  double max_speed_mps = 15.0;        // plausible agent speed, (0, 100] m/s
  double max_abs_position_m = 1e4;    // plausible |p_W|, (0, 1e7] m
  double jump_allowance_m = 0.5;      // position noise tolerated on top of speed * dt, [0, 100] m
  int jump_confirm_samples = 3;       // consistent samples that confirm a jump, [1, 100]

  std::string Validate() const;
  bool IsValid() const { return Validate().empty(); }
};

struct AgentFilterCounters {
  uint64_t stale = 0;
  uint64_t invalid = 0;
  uint64_t jump = 0;
  uint64_t overflow = 0;  // a new agent while kMaxAgents others are alive: not tracked
};

class AgentFilter {
 public:
  // Agents tracked at once: a flood of made-up ids cannot grow the filter (or the NMPC's
  // obstacle list) without bound; expired tracks are reused.
  static constexpr size_t kMaxAgents = 64;

  explicit AgentFilter(const AgentFilterOptions& options);

  // Offers one sample at local time now_ns; returns whether it was accepted.
  bool Offer(const AgentObstacle& sample, int64_t now_ns);

  // Expires old states and writes the valid ones at now_ns into out (cleared first).
  void Valid(int64_t now_ns, std::vector<AgentObstacle>* out);

  const AgentFilterCounters& counters() const { return counters_; }

 private:
  struct Track {
    AgentObstacle last;      // last accepted
    AgentObstacle pending;   // last rejected jump candidate
    int pending_count = 0;
    int64_t last_offered_ns = 0;  // stamp of the last offered sample (ordering)
    bool alive = true;
  };

  bool Consistent(const AgentObstacle& from, const AgentObstacle& to) const;

  AgentFilterOptions options_;
  std::vector<Track> tracks_;
  AgentFilterCounters counters_;
};

}  // namespace magpie::control
