#include "magpie/mission/claims.hpp"

#include <algorithm>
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
  } else if (!(credible_slack_m >= 0.0 && credible_slack_m <= 100.0)) {
    err << "credible_slack_m = " << credible_slack_m << ", expected [0, 100] m";
  } else if (!(approach_speed_mps > 0.0 && approach_speed_mps <= 50.0)) {
    err << "approach_speed_mps = " << approach_speed_mps << ", expected (0, 50] m/s";
  } else if (!(approach_grace_s >= 0.0 && approach_grace_s <= 600.0)) {
    err << "approach_grace_s = " << approach_grace_s << ", expected [0, 600] s";
  } else if (!(near_m > 0.0 && near_m <= 50.0)) {
    err << "near_m = " << near_m << ", expected (0, 50] m";
  } else if (!(max_hold_s > 0.0 && max_hold_s <= 3600.0)) {
    err << "max_hold_s = " << max_hold_s << ", expected (0, 3600] s";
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
  for (const auto& peer : peers) {
    if (peer.agent_id == mine_id) continue;
    if (!PeerFresh(peer, now_ns, options)) continue;
    if (!SameObject(peer.claim, mine, options.match_radius_m)) continue;
    if (ClaimBeats(peer.claim, peer.agent_id, mine, mine_id)) return &peer;
  }
  return nullptr;
}

bool PeerFresh(const PeerState& peer, int64_t now_ns, const ClaimOptions& options) {
  const int64_t timeout_ns = static_cast<int64_t>(options.peer_timeout_s * 1e9);
  return now_ns - peer.stamp_ns <= timeout_ns && peer.stamp_ns - now_ns <= timeout_ns;
}

namespace {
std::string Fixed1(double v) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(1);
  s << v;
  return s.str();
}
std::string Meters(double v) { return Fixed1(v) + " m"; }
}  // namespace

void ClaimJudge::Discredit(ObjectRecord& o, const std::string& who, const std::string& why) {
  o.discredited = true;
  ++discredited_;
  last_reason_ = who + ": " + o.claim.color + " object at (" + Meters(o.claim.p_WO.x()) + ", " +
                 Meters(o.claim.p_WO.y()) + "): " + why;
}

bool ClaimJudge::Credible(PeerRecord& peer, const PeerState& state, int64_t now_ns, const ClaimOptions& options) {
  const Claim& c = state.claim;
  ObjectRecord* o = nullptr;
  for (auto& rec : peer.objects) {
    if (SameObject(rec.claim, c, options.match_radius_m)) {
      o = &rec;
      break;
    }
  }
  if (o == nullptr) {
    if (peer.objects.size() >= kMaxObjectsPerPeer) {
      // The least recently claimed object is forgotten (a claimant cycling through more objects
      // than this starts from scratch on them: the hold rule still ends each claim).
      auto oldest = peer.objects.begin();
      for (auto it = peer.objects.begin(); it != peer.objects.end(); ++it) {
        if (it->last_seen_ns < oldest->last_seen_ns) oldest = it;
      }
      peer.objects.erase(oldest);
    }
    ObjectRecord rec;
    rec.claim = c;
    rec.first_seen_ns = now_ns;
    rec.last_seen_ns = now_ns;
    rec.claimed_distance_m = c.carrying ? 0.0 : std::max(0.0, c.priority);
    peer.objects.push_back(rec);
    o = &peer.objects.back();
  }
  // The record follows the claim (a moving object's claim moves with it), discredited or not.
  o->claim = c;
  o->last_seen_ns = now_ns;
  if (o->discredited) return false;
  const int64_t dt_ns = peer.last_judged_ns < 0 ? 0 : std::min<int64_t>(now_ns - peer.last_judged_ns, 1'000'000'000);
  const double d = (state.p_WB.head<2>() - c.p_WO.head<2>()).norm();
  const bool near = d <= options.near_m;
  if (near) o->seen_near = true;
  if (!c.carrying && d > c.priority + options.credible_slack_m) {
    Discredit(*o, state.agent_id, "claims " + Meters(c.priority) + " but is " + Meters(d) + " away");
    return false;
  }
  if (c.carrying && !o->seen_near) {
    Discredit(*o, state.agent_id, "claims to carry it but was never seen near it (" + Meters(d) + " away)");
    return false;
  }
  const double deadline_s = o->claimed_distance_m / options.approach_speed_mps + options.approach_grace_s;
  if (!o->seen_near && static_cast<double>(now_ns - o->first_seen_ns) * 1e-9 > deadline_s) {
    Discredit(*o, state.agent_id,
              "not near it " + Fixed1(deadline_s) + " s after claiming it from " + Meters(o->claimed_distance_m));
    return false;
  }
  if (near || c.carrying) o->hold_ns += dt_ns;
  if (static_cast<double>(o->hold_ns) * 1e-9 > options.max_hold_s) {
    Discredit(*o, state.agent_id, "held it longer than " + Fixed1(options.max_hold_s) + " s");
    return false;
  }
  return true;
}

std::vector<PeerState> ClaimJudge::Judge(const std::vector<PeerState>& peers, int64_t now_ns,
                                         const ClaimOptions& options) {
  std::vector<PeerState> out = peers;
  for (PeerState& p : out) {
    if (!PeerFresh(p, now_ns, options)) {
      // Silent: its last claim is what a takeover would inherit; not one that was discredited.
      auto it = peers_.find(p.agent_id);
      if (it != peers_.end() && p.claim.active) {
        for (const auto& rec : it->second.objects) {
          if (rec.discredited && SameObject(rec.claim, p.claim, options.match_radius_m)) p.claim.active = false;
        }
      }
      continue;
    }
    auto it = peers_.find(p.agent_id);
    if (it == peers_.end()) {
      if (peers_.size() >= kMaxPeers) {
        auto oldest = peers_.begin();
        for (auto jt = peers_.begin(); jt != peers_.end(); ++jt) {
          if (jt->second.last_heard_ns < oldest->second.last_heard_ns) oldest = jt;
        }
        peers_.erase(oldest);
      }
      it = peers_.emplace(p.agent_id, PeerRecord()).first;
    }
    PeerRecord& rec = it->second;
    rec.last_heard_ns = now_ns;
    if (p.claim.active && !Credible(rec, p, now_ns, options)) p.claim.active = false;
    rec.last_judged_ns = now_ns;
  }
  return out;
}

}  // namespace magpie::mission
