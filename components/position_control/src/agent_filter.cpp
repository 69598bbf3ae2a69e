#include "magpie/position_control/agent_filter.hpp"

#include <cmath>
#include <sstream>

namespace magpie::control {

std::string AgentFilterOptions::Validate() const {
  std::ostringstream err;
  if (!(std::isfinite(lifespan_s) && lifespan_s > 0 && lifespan_s <= 10)) {
    err << "lifespan_s must be in (0, 10] s; ";
  }
  if (!(std::isfinite(max_future_s) && max_future_s >= 0 && max_future_s <= 1)) {
    err << "max_future_s must be in [0, 1] s; ";
  }
  if (!(std::isfinite(max_speed_mps) && max_speed_mps > 0 && max_speed_mps <= 100)) {
    err << "max_speed_mps must be in (0, 100] m/s; ";
  }
  if (!(std::isfinite(max_abs_position_m) && max_abs_position_m > 0 &&
        max_abs_position_m <= 1e7)) {
    err << "max_abs_position_m must be in (0, 1e7] m; ";
  }
  if (!(std::isfinite(jump_allowance_m) && jump_allowance_m >= 0 && jump_allowance_m <= 100)) {
    err << "jump_allowance_m must be in [0, 100] m; ";
  }
  if (jump_confirm_samples < 1 || jump_confirm_samples > 100) {
    err << "jump_confirm_samples must be in [1, 100]; ";
  }
  return err.str();
}

AgentFilter::AgentFilter(const AgentFilterOptions& options) : options_(options) {}

bool AgentFilter::Consistent(const AgentObstacle& from, const AgentObstacle& to) const {
  const double dt = 1e-9 * static_cast<double>(to.stamp_ns - from.stamp_ns);
  const double allowed = options_.jump_allowance_m + options_.max_speed_mps * std::abs(dt);
  return (to.p_W - from.p_W).norm() <= allowed;
}

bool AgentFilter::Offer(const AgentObstacle& s, int64_t now_ns) {
  if (!s.p_W.allFinite() || !s.v_W.allFinite() || s.p_W.norm() > options_.max_abs_position_m ||
      s.v_W.norm() > options_.max_speed_mps) {
    ++counters_.invalid;
    return false;
  }
  const double age_s = 1e-9 * static_cast<double>(now_ns - s.stamp_ns);
  if (age_s > options_.lifespan_s || age_s < -options_.max_future_s) {
    ++counters_.stale;
    return false;
  }
  Track* track = nullptr;
  for (auto& t : tracks_) {
    if (t.last.id == s.id) track = &t;
  }
  if (track == nullptr || !track->alive) {
    if (track == nullptr) {
      for (auto& t : tracks_) {
        if (!t.alive) {
          track = &t;  // an expired track's slot
          break;
        }
      }
    }
    if (track == nullptr) {
      if (tracks_.size() >= kMaxAgents) {
        ++counters_.overflow;
        return false;
      }
      tracks_.push_back(Track());
      track = &tracks_.back();
    }
    *track = Track();
    track->last = s;
    track->last_offered_ns = s.stamp_ns;
    return true;
  }
  if (s.stamp_ns <= track->last_offered_ns) {
    ++counters_.stale;  // duplicate or out of order
    return false;
  }
  track->last_offered_ns = s.stamp_ns;
  if (Consistent(track->last, s)) {
    track->last = s;
    track->pending_count = 0;
    return true;
  }
  // A jump: accept only once confirmed by consecutive mutually consistent samples.
  if (track->pending_count > 0 && Consistent(track->pending, s)) {
    ++track->pending_count;
  } else {
    track->pending_count = 1;
  }
  track->pending = s;
  if (track->pending_count >= options_.jump_confirm_samples) {
    track->last = s;
    track->pending_count = 0;
    return true;
  }
  ++counters_.jump;
  return false;
}

void AgentFilter::Valid(int64_t now_ns, std::vector<AgentObstacle>* out) {
  out->clear();
  for (auto& t : tracks_) {
    if (!t.alive) continue;
    const double age_s = 1e-9 * static_cast<double>(now_ns - t.last.stamp_ns);
    if (age_s > options_.lifespan_s) {
      t.alive = false;
      ++counters_.stale;
      continue;
    }
    out->push_back(t.last);
  }
}

}  // namespace magpie::control
