#include "magpie/mission/takeover.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace magpie::mission {

std::string TakeoverOptions::Validate() const {
  std::ostringstream err;
  if (!(std::isfinite(lost_timeout_s) && lost_timeout_s > 0.0 && lost_timeout_s <= 600.0)) {
    err << "lost_timeout_s = " << lost_timeout_s << ", expected (0, 600] s";
  } else if (!(std::isfinite(never_heard_timeout_s) && never_heard_timeout_s > 0.0 &&
               never_heard_timeout_s <= 3600.0)) {
    err << "never_heard_timeout_s = " << never_heard_timeout_s << ", expected (0, 3600] s";
  } else if (!(std::isfinite(lost_vehicle_radius_m) && lost_vehicle_radius_m > 0.0 &&
               lost_vehicle_radius_m <= 20.0)) {
    err << "lost_vehicle_radius_m = " << lost_vehicle_radius_m << ", expected (0, 20] m";
  } else if (!(std::isfinite(help_min_gain_m) && help_min_gain_m > 0.0 && help_min_gain_m <= 1e4)) {
    err << "help_min_gain_m = " << help_min_gain_m << ", expected (0, 1e4] m";
  } else if (!(std::isfinite(help_ahead_m) && help_ahead_m >= 0.0 && help_ahead_m <= 1e3)) {
    err << "help_ahead_m = " << help_ahead_m << ", expected [0, 1e3] m";
  }
  return err.str();
}

std::vector<int> LostMembers(const std::vector<MemberState>& members, int own_index,
                             int64_t now_ns, double flight_s, const TakeoverOptions& options) {
  std::vector<int> lost;
  if (!options.enabled) return lost;
  const auto timeout_ns = static_cast<int64_t>(options.lost_timeout_s * 1e9);
  for (int i = 0; i < static_cast<int>(members.size()); ++i) {
    if (i == own_index) continue;
    const MemberState& m = members[i];
    const bool heard = m.last_heard_ns >= 0;
    const bool silent = heard && now_ns - m.last_heard_ns > timeout_ns;
    const bool grounded_with_work = heard && !silent && m.on_ground &&
                                    m.sweep_next_index < m.sweep_waypoints;
    const bool never_heard = !heard && flight_s > options.never_heard_timeout_s;
    if (silent || grounded_with_work || never_heard) lost.push_back(i);
  }
  return lost;
}

std::vector<TakeoverPiece> SplitRemainder(const std::vector<planning::SweepPlan>& plans,
                                          const std::vector<int>& lost,
                                          const std::vector<size_t>& next, int own_index) {
  std::vector<TakeoverPiece> mine;
  const int n = static_cast<int>(plans.size());
  if (own_index < 0 || own_index >= n) return mine;
  std::vector<int> alive;
  for (int i = 0; i < n; ++i) {
    if (std::find(lost.begin(), lost.end(), i) == lost.end()) alive.push_back(i);
  }
  const auto rank = std::find(alive.begin(), alive.end(), own_index);
  if (rank == alive.end()) return mine;  // we are "lost" ourselves: nothing to take
  const size_t me = static_cast<size_t>(rank - alive.begin());
  std::vector<int> sorted_lost = lost;
  std::sort(sorted_lost.begin(), sorted_lost.end());
  for (int j : sorted_lost) {
    if (j < 0 || j >= n) continue;
    const auto& w = plans[j].waypoints;
    size_t begin = std::min(j < static_cast<int>(next.size()) ? next[j] : 0, w.size());
    if (begin >= w.size()) continue;
    // The leg it was on is swept again from its start (it broke off somewhere along it).
    while (begin > 0 && (w[begin].kind == planning::WaypointKind::kLegEnd ||
                         w[begin].kind == planning::WaypointKind::kDetour)) {
      --begin;
    }
    // Cumulative horizontal path length from the first remaining waypoint.
    std::vector<double> s(w.size() - begin, 0.0);
    for (size_t k = begin + 1; k < w.size(); ++k) {
      s[k - begin] = s[k - begin - 1] + (w[k].p_W - w[k - 1].p_W).head<2>().norm();
    }
    const double total = s.back();
    // Piece p covers [cut(p), cut(p+1)); cuts fall on leg starts where possible, so a leg is
    // never split between two agents.
    auto cut = [&](size_t p) -> size_t {
      if (p == 0) return begin;
      if (p >= alive.size()) return w.size();
      const double target = total * static_cast<double>(p) / static_cast<double>(alive.size());
      size_t k = begin;
      while (k < w.size() && s[k - begin] < target) ++k;
      while (k < w.size() && k > begin && w[k].kind != planning::WaypointKind::kLegStart) ++k;
      return k;
    };
    const TakeoverPiece piece{j, cut(me), cut(me + 1)};
    if (piece.begin < piece.end) mine.push_back(piece);
  }
  return mine;
}

namespace {

bool Lost(const std::vector<int>& lost, int i) {
  return std::find(lost.begin(), lost.end(), i) != lost.end();
}

// Member i is heard, not lost, in the air and flying the plan we hold for it.
bool Live(const std::vector<planning::SweepPlan>& plans, const std::vector<MemberState>& members,
          const std::vector<int>& lost, int i) {
  if (i < 0 || i >= static_cast<int>(members.size()) || Lost(lost, i)) return false;
  const MemberState& m = members[i];
  return m.index >= 0 && m.last_heard_ns >= 0 && !m.on_ground &&
         (i >= static_cast<int>(plans.size()) || m.sweep_waypoints == plans[i].waypoints.size());
}

}  // namespace

TakeoverPiece ChooseHelp(const std::vector<planning::SweepPlan>& plans,
                         const std::vector<MemberState>& members, const std::vector<int>& lost,
                         int own_index, const Eigen::Vector2d& p_own_W, double transit_factor,
                         const TakeoverOptions& options) {
  TakeoverPiece best;
  if (!options.enabled || !options.help_enabled) return best;
  const int n = static_cast<int>(std::min(plans.size(), members.size()));
  double best_gain = options.help_min_gain_m;
  for (int j = 0; j < n; ++j) {
    if (j == own_index || !Live(plans, members, lost, j) || members[j].help_region >= 0) continue;
    bool helped = false;
    for (int h = 0; h < n; ++h) {
      helped |= h != j && members[h].help_region == j && Live(plans, members, lost, h);
    }
    if (helped) continue;
    const auto& w = plans[j].waypoints;
    const MemberState& m = members[j];
    if (m.sweep_end_fraction > 0.0) continue;  // cut inside a leg already
    const size_t next = m.sweep_next_index;
    const size_t end = std::min<size_t>(m.sweep_end, w.size());
    if (next >= end) continue;
    // Path length from the member: its position projected on the leg it flies (or waypoint
    // `next` when unknown), then along the waypoints.
    const size_t first = next == 0 ? 0 : next - 1;
    double t_member = 0.0;  // fraction of the segment first -> next already flown
    if (next > 0 && m.p_W.allFinite()) {
      const Eigen::Vector2d a = w[first].p_W.head<2>(), b = w[next].p_W.head<2>();
      const double len2 = (b - a).squaredNorm();
      if (len2 > 1e-9) t_member = std::clamp((m.p_W - a).dot(b - a) / len2, 0.0, 1.0);
    }
    std::vector<double> s(end - first, 0.0);  // path length from waypoint `first`
    for (size_t k = first + 1; k < end; ++k) {
      s[k - first] = s[k - first - 1] + (w[k].p_W - w[k - 1].p_W).head<2>().norm();
    }
    const double flown = next > 0 ? t_member * s[next - first] : 0.0;
    const double total = s.back() - flown;
    auto consider = [&](size_t k, double f) {
      const Eigen::Vector3d cut = CutPoint(plans[j], k, f);
      const double at = (f > 0.0 ? s[k - 1 - first] + f * (s[k - first] - s[k - 1 - first])
                                 : s[k - first]) -
                        flown;
      if (at <= 0.0) return;
      const double transit = (cut.head<2>() - p_own_W).norm() * transit_factor;
      const double cost = std::max(at, total - at + transit);
      const double gain = total - cost;
      if (gain > best_gain) {
        best_gain = gain;
        best = TakeoverPiece{j, k, end, f};
      }
    };
    for (size_t k = next; k < end; ++k) {
      if (k > next && w[k].kind == planning::WaypointKind::kLegStart) consider(k, 0.0);
      // Inside a sweep leg (k - 1 its start, k its end): tenths, ahead of the member.
      if (k == 0 || w[k].kind != planning::WaypointKind::kLegEnd ||
          w[k - 1].kind != planning::WaypointKind::kLegStart) {
        continue;
      }
      const double len = (w[k].p_W - w[k - 1].p_W).head<2>().norm();
      if (len < 1e-6) continue;
      const double min_f = k == next ? t_member + options.help_ahead_m / len : 0.0;
      for (int tenth = 1; tenth <= 9; ++tenth) {
        const double f = 0.1 * tenth;
        if (f >= min_f) consider(k, f);
      }
    }
  }
  return best;
}

Eigen::Vector3d CutPoint(const planning::SweepPlan& plan, size_t index, double fraction) {
  const auto& w = plan.waypoints;
  if (index >= w.size()) return w.empty() ? Eigen::Vector3d::Zero() : w.back().p_W;
  if (!(fraction > 0.0) || index == 0) return w[index].p_W;
  return w[index - 1].p_W + std::min(fraction, 1.0) * (w[index].p_W - w[index - 1].p_W);
}

bool HelpStands(const TakeoverPiece& offer, const std::vector<MemberState>& members,
                const std::vector<int>& lost, int own_index) {
  const int j = offer.region;
  if (j < 0 || j >= static_cast<int>(members.size()) || j == own_index || Lost(lost, j)) {
    return false;
  }
  const MemberState& m = members[j];
  if (m.last_heard_ns < 0 || m.sweep_next_index > offer.begin) return false;
  for (int h = 0; h < own_index && h < static_cast<int>(members.size()); ++h) {
    if (h != j && members[h].help_region == j && members[h].last_heard_ns >= 0 && !Lost(lost, h) &&
        !members[h].on_ground) {
      return false;
    }
  }
  return true;
}

const MemberState* StandingOffer(const std::vector<MemberState>& members,
                                 const std::vector<int>& lost, int own_index,
                                 size_t own_waypoints) {
  for (int h = 0; h < static_cast<int>(members.size()); ++h) {
    const MemberState& m = members[h];
    if (h == own_index || m.help_region != own_index || m.last_heard_ns < 0 || Lost(lost, h)) {
      continue;
    }
    if (m.on_ground && m.help_next < own_waypoints) continue;
    return &m;
  }
  return nullptr;
}

}  // namespace magpie::mission
