#include "magpie/mission/object_memory.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace magpie::mission {

std::string ObjectMemoryOptions::Validate() const {
  std::ostringstream err;
  if (!(match_radius_m > 0.0 && match_radius_m <= 20.0)) {
    err << "match_radius_m = " << match_radius_m << ", expected (0, 20] m";
  } else if (!(forget_after_s > 0.0 && forget_after_s <= 1e4)) {
    err << "forget_after_s = " << forget_after_s << ", expected (0, 1e4] s";
  } else if (max_failures < 1 || max_failures > 100) {
    err << "max_failures = " << max_failures << ", expected [1, 100]";
  } else if (!(turn_baseline_s >= 0.0 && turn_baseline_s <= 5.0)) {
    err << "turn_baseline_s = " << turn_baseline_s << ", expected [0, 5] s";
  } else if (!(turn_filter_tau_s >= 0.0 && turn_filter_tau_s <= 10.0)) {
    err << "turn_filter_tau_s = " << turn_filter_tau_s << ", expected [0, 10] s";
  } else if (!(max_turn_rate_radps >= 0.0 && max_turn_rate_radps <= 10.0)) {
    err << "max_turn_rate_radps = " << max_turn_rate_radps << ", expected [0, 10] rad/s";
  } else if (!(turn_min_speed_mps >= 0.0 && turn_min_speed_mps <= 10.0)) {
    err << "turn_min_speed_mps = " << turn_min_speed_mps << ", expected [0, 10] m/s";
  }
  return err.str();
}

void ObjectMemory::UpdateTurnRate(KnownObject* o, TrackedObject* t) const {
  const double previous = o->last.turn_rate_radps;
  t->turn_rate_radps = previous;
  const Eigen::Vector2d v = t->v_WO_W.head<2>();
  if (options_.turn_baseline_s <= 0.0 || !(v.norm() >= options_.turn_min_speed_mps) ||
      !v.allFinite()) {
    t->turn_rate_radps = 0.0;
    o->velocity_history.clear();
    return;
  }
  auto& h = o->velocity_history;
  if (!h.empty() && t->stamp_ns <= h.back().first) return;  // not newer: nothing to learn
  const int64_t baseline_ns = static_cast<int64_t>(options_.turn_baseline_s * 1e9);
  // The newest sample at least a baseline old; older ones are no longer needed.
  int base = -1;
  for (int i = static_cast<int>(h.size()) - 1; i >= 0; --i) {
    if (t->stamp_ns - h[static_cast<size_t>(i)].first >= baseline_ns) {
      base = i;
      break;
    }
  }
  if (base >= 0 && t->stamp_ns - h[static_cast<size_t>(base)].first > 4 * baseline_ns) {
    // A gap (the object was out of sight): the heading change over it may have wrapped and is
    // no current turn rate. Start over, straight until a baseline has been seen again.
    h.clear();
    base = -1;
    t->turn_rate_radps = 0.0;
  }
  if (base >= 0) {
    const auto& [stamp0, v0] = h[static_cast<size_t>(base)];
    const double dt = 1e-9 * static_cast<double>(t->stamp_ns - stamp0);
    // Signed angle from v0 to v (ENU, + = counter-clockwise = left).
    const double angle = std::atan2(v0.x() * v.y() - v0.y() * v.x(), v0.dot(v));
    const double measured = std::clamp(angle / dt, -options_.max_turn_rate_radps,
                                       options_.max_turn_rate_radps);
    // Time since the previous sample (h holds at least the base one here).
    const double step_s = 1e-9 * static_cast<double>(t->stamp_ns - h.back().first);
    const double alpha = options_.turn_filter_tau_s > 0.0
                             ? std::clamp(step_s / (options_.turn_filter_tau_s + step_s), 0.0, 1.0)
                             : 1.0;
    t->turn_rate_radps = previous + alpha * (measured - previous);
    h.erase(h.begin(), h.begin() + base);
  }
  h.emplace_back(t->stamp_ns, v);
}

void ObjectMemory::Update(const std::vector<TrackedObject>& tracks, int64_t now_ns) {
  std::vector<bool> used(objects_.size(), false);
  for (const auto& t : tracks) {
    int match = -1;
    for (size_t i = 0; i < objects_.size(); ++i) {
      if (!used[i] && objects_[i].last.track_id == t.track_id && objects_[i].last.color == t.color) {
        match = static_cast<int>(i);
        break;
      }
    }
    if (match < 0) {
      double best = options_.match_radius_m;
      for (size_t i = 0; i < objects_.size(); ++i) {
        if (used[i] || objects_[i].last.color != t.color) continue;
        const double d = (objects_[i].last.p_WO.head<2>() - t.p_WO.head<2>()).norm();
        if (d <= best) {
          best = d;
          match = static_cast<int>(i);
        }
      }
    }
    if (match < 0) {
      KnownObject o;
      o.id = next_id_++;
      o.last = t;
      o.last.turn_rate_radps = 0.0;
      UpdateTurnRate(&o, &o.last);
      objects_.push_back(o);
      used.push_back(true);
      continue;
    }
    objects_[match].inherited = false;  // seen by us now
    if (t.stamp_ns >= objects_[match].last.stamp_ns) {
      TrackedObject updated = t;
      UpdateTurnRate(&objects_[match], &updated);
      objects_[match].last = updated;
    }
    used[match] = true;
  }
  objects_.erase(std::remove_if(objects_.begin(), objects_.end(),
                                [&](const KnownObject& o) {
                                  const double pardoned_s =
                                      o.pardoned_ns < 0
                                          ? AgeS(o, now_ns)
                                          : 1e-9 * static_cast<double>(now_ns - o.pardoned_ns);
                                  return !o.blacklisted && !o.inherited &&
                                         std::min(AgeS(o, now_ns), pardoned_s) >
                                             options_.forget_after_s;
                                }),
                 objects_.end());
}

KnownObject* ObjectMemory::Find(int id) {
  for (auto& o : objects_) {
    if (o.id == id) return &o;
  }
  return nullptr;
}

const KnownObject* ObjectMemory::Find(int id) const {
  for (const auto& o : objects_) {
    if (o.id == id) return &o;
  }
  return nullptr;
}

double ObjectMemory::AgeS(const KnownObject& o, int64_t now_ns) {
  return 1e-9 * static_cast<double>(now_ns - o.last.stamp_ns) + o.last.time_since_update_s;
}

bool ObjectMemory::Fresh(int id, int64_t now_ns, double max_age_s, TrackedObject* track) const {
  const KnownObject* o = Find(id);
  if (!o || AgeS(*o, now_ns) > max_age_s) return false;
  if (track) *track = o->last;
  return true;
}

bool ObjectMemory::RecordFailure(int id) {
  KnownObject* o = Find(id);
  if (!o || o->blacklisted) return false;
  ++o->failures;
  if (o->failures >= options_.max_failures) {
    o->blacklisted = true;
    return true;
  }
  return false;
}

int ObjectMemory::Inherit(const Eigen::Vector3d& p_WO, const std::string& color, int64_t stamp_ns) {
  for (auto& o : objects_) {
    if (o.last.color == color && (o.last.p_WO.head<2>() - p_WO.head<2>()).norm() <= options_.match_radius_m) {
      o.inherited = true;
      return o.id;
    }
  }
  KnownObject o;
  o.id = next_id_++;
  o.last.stamp_ns = stamp_ns;
  o.last.p_WO = p_WO;
  o.last.color = color;
  // Not seen by us: as old as the forgetting horizon, so nothing treats it as fresh.
  o.last.time_since_update_s = options_.forget_after_s;
  o.inherited = true;
  objects_.push_back(o);
  return o.id;
}

void ObjectMemory::Remove(int id) {
  objects_.erase(std::remove_if(objects_.begin(), objects_.end(),
                                [id](const KnownObject& o) { return o.id == id; }),
                 objects_.end());
}

int ObjectMemory::Pardon(int64_t now_ns) {
  int n = 0;
  for (auto& o : objects_) {
    if (!o.blacklisted) continue;
    o.blacklisted = false;
    o.failures = 0;
    ++o.pardons;
    o.pardoned_ns = now_ns;
    ++n;
  }
  return n;
}

int ObjectMemory::CountActive() const {
  return static_cast<int>(std::count_if(objects_.begin(), objects_.end(),
                                        [](const KnownObject& o) { return !o.blacklisted; }));
}

int ObjectMemory::CountBlacklisted() const {
  return static_cast<int>(objects_.size()) - CountActive();
}

}  // namespace magpie::mission
