// Decentralized object claims (no central planner; only AgentState crosses the network).
//
// Each agent announces the object it goes for by world position + colour (track ids are per
// agent) with a priority. Two claims name the same object when the colours match and the
// horizontal distance is within match_radius_m. The better claim keeps the object; the other agent
// gives it up (and leaves it alone for yield_hold_s after the peer's claim was last seen).
//
// Order (deterministic, the same on every agent):
//  1. a carrying claim beats a non-carrying one (the object is already in someone's gripper);
//  2. the lower priority value wins: the horizontal agent-object distance when the claim was made,
//     rounded to 1 mm so that every agent compares the same numbers;
//  3. equal priorities (within 1 mm): the lexicographically smaller agent id wins.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "magpie/mission/types.hpp"

namespace magpie::mission {

struct ClaimOptions {
  double match_radius_m = 1.0;  // claims within this horizontal distance (and same colour) name
                                // the same object, (0, 20] m
  double peer_timeout_s = 2.0;  // a peer's AgentState older than this is ignored, (0, 60] s
  double yield_hold_s = 5.0;    // leave a yielded object alone this long after the winning claim
                                // was last seen, [0, 600] s
  // Credibility (ClaimJudge): a peer's claim counts only while what the claimant does fits it.
  double credible_slack_m = 2.0;    // a claimant may be this much farther (horizontally) from its
                                    // object than the distance it claimed, [0, 100] m
  double approach_speed_mps = 0.5;  // the slowest a credible claimant closes in, (0, 50] m/s
  double approach_grace_s = 20.0;   // added to claimed distance / speed: by then it must have
                                    // been near its object, [0, 600] s
  double near_m = 3.0;              // horizontally this close, a claimant is at its object, (0, 50] m
  double max_hold_s = 120.0;        // the longest a claimant may hold one object (near it or
                                    // carrying it) before its claim stops counting, (0, 3600] s

  std::string Validate() const;
  bool IsValid() const { return Validate().empty(); }
};

// Claim priority: horizontal distance from the agent to the object, rounded to 1 mm (m).
double ClaimPriority(const Eigen::Vector3d& p_WB, const Eigen::Vector3d& p_WO);

bool SameObject(const Claim& a, const Claim& b, double match_radius_m);

// AgentState carries the priority as int32 (smaller wins) and no carrying flag: the claim's
// priority in millimetres, and -1 while carrying (beats every distance). Decode inverts it.
int32_t EncodeClaimPriority(const Claim& claim);
void DecodeClaimPriority(int32_t wire, Claim* claim);

// True when `theirs` (announced by their_id) beats `mine` (mine_id). Both must be active.
bool ClaimBeats(const Claim& theirs, const std::string& their_id, const Claim& mine,
                const std::string& mine_id);

// Whether a peer's state is fresh: stamped within peer_timeout_s of now, either way (a stamp
// from the future is as suspect as an old one).
bool PeerFresh(const PeerState& peer, int64_t now_ns, const ClaimOptions& options);

// The first fresh peer whose claim names the same object as `mine` and beats it; nullptr when
// `mine` stands.
const PeerState* WinningPeer(const std::vector<PeerState>& peers, int64_t now_ns,
                             const Claim& mine, const std::string& mine_id,
                             const ClaimOptions& options);

// Judges the peers' claims by what the claimants do: only AgentState crosses the network, so a
// faulty or malicious member can claim any object at any priority, and honest agents would yield
// it forever. A fresh peer's active claim counts while
//   - it is consistent: a claimant that does not carry it is no farther from the object than
//     the distance it claimed plus credible_slack_m (a claim of distance 0 from across the arena
//     is a lie);
//   - it progresses: the claimant was near its object (near_m) within claimed distance /
//     approach_speed_mps + approach_grace_s of the claim's first sight, and a carrying claim
//     was seen near its object (or is near it now);
//   - it ends: the claimant holds the object (near it or carrying it) for at most max_hold_s in
//     all, over every claim it makes on that object (dropping and re-making a claim does not
//     reset the clock).
// A claim that fails is discredited for good for that claimant and object (the peer may still
// claim other objects). Deterministic: only the inputs count. Memory is bounded: max_peers
// claimants (the least recently heard forgotten first), max_objects objects per claimant.
class ClaimJudge {
 public:
  static constexpr size_t kMaxPeers = 64;
  static constexpr size_t kMaxObjectsPerPeer = 32;

  // `peers` as the mission sees them, with every claim that does not count deactivated; call
  // once per tick with non-decreasing now_ns.
  std::vector<PeerState> Judge(const std::vector<PeerState>& peers, int64_t now_ns, const ClaimOptions& options);

  uint64_t discredited() const { return discredited_; }
  // "faulty1_3: claimed red at 0.0 m from 28.3 m away" (empty before the first).
  const std::string& last_reason() const { return last_reason_; }

 private:
  struct ObjectRecord {
    Claim claim;                  // the latest claim on it (position follows the claimant's track)
    int64_t first_seen_ns = 0;
    int64_t last_seen_ns = 0;
    double claimed_distance_m = 0.0;  // the priority of the claim when first seen
    bool seen_near = false;
    int64_t hold_ns = 0;          // near it or carrying it, summed
    bool discredited = false;
  };
  struct PeerRecord {
    std::vector<ObjectRecord> objects;
    int64_t last_heard_ns = 0;
    int64_t last_judged_ns = -1;
  };
  bool Credible(PeerRecord& peer, const PeerState& state, int64_t now_ns, const ClaimOptions& options);
  void Discredit(ObjectRecord& o, const std::string& who, const std::string& why);

  std::map<std::string, PeerRecord> peers_;
  uint64_t discredited_ = 0;
  std::string last_reason_;
};

}  // namespace magpie::mission
