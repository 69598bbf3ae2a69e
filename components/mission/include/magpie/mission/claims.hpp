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

// The first fresh peer (stamp within peer_timeout_s of now) whose claim names the same object as
// `mine` and beats it; nullptr when `mine` stands.
const PeerState* WinningPeer(const std::vector<PeerState>& peers, int64_t now_ns,
                             const Claim& mine, const std::string& mine_id,
                             const ClaimOptions& options);

}  // namespace magpie::mission
