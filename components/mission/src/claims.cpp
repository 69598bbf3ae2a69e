#include "magpie/mission/claims.hpp"

#include <cmath>
#include <sstream>

namespace magpie::mission {

std::string ClaimOptions::Validate() const {
  std::ostringstream err;
  if (!(match_radius_m > 0.0 && match_radius_m <= 20.0)) {
    err << "match_radius_m = " << match_radius_m << ", expected (0, 20] m";
  } else if (!(peer_timeout_s > 0.0 && peer_timeout_s <= 60.0)) {
    err << "peer_timeout_s = " << peer_timeout_s << ", expected (0, 60] s";
  } else if (!(yield_hold_s >= 0.0 && yield_hold_s <= 600.0)) {
    err << "yield_hold_s = " << yield_hold_s << ", expected [0, 600] s";
  }
  return err.str();
}

double ClaimPriority(const Eigen::Vector3d& p_WB, const Eigen::Vector3d& p_WO) {
  return std::round((p_WB.head<2>() - p_WO.head<2>()).norm() * 1000.0) / 1000.0;
}

int32_t EncodeClaimPriority(const Claim& claim) {
  if (claim.carrying) return -1;
  const double mm = std::round(claim.priority * 1000.0);
  if (!(mm >= 0.0)) return 0;
  return mm >= 2147483647.0 ? 2147483647 : static_cast<int32_t>(mm);
}

void DecodeClaimPriority(int32_t wire, Claim* claim) {
  claim->carrying = wire < 0;
  claim->priority = wire < 0 ? 0.0 : static_cast<double>(wire) / 1000.0;
}

bool SameObject(const Claim& a, const Claim& b, double match_radius_m) {
  return a.active && b.active && a.color == b.color &&
         (a.p_WO.head<2>() - b.p_WO.head<2>()).norm() <= match_radius_m;
}

bool ClaimBeats(const Claim& theirs, const std::string& their_id, const Claim& mine,
                const std::string& mine_id) {
  if (theirs.carrying != mine.carrying) return theirs.carrying;
  if (std::abs(theirs.priority - mine.priority) > 0.5e-3) return theirs.priority < mine.priority;
  return their_id < mine_id;
}

const PeerState* WinningPeer(const std::vector<PeerState>& peers, int64_t now_ns,
                             const Claim& mine, const std::string& mine_id,
                             const ClaimOptions& options) {
  if (!mine.active) return nullptr;
  const int64_t timeout_ns = static_cast<int64_t>(options.peer_timeout_s * 1e9);
  for (const auto& peer : peers) {
    if (peer.agent_id == mine_id) continue;
    if (now_ns - peer.stamp_ns > timeout_ns) continue;
    if (!SameObject(peer.claim, mine, options.match_radius_m)) continue;
    if (ClaimBeats(peer.claim, peer.agent_id, mine, mine_id)) return &peer;
  }
  return nullptr;
}

}  // namespace magpie::mission
