#include "magpie/mission/object_memory.hpp"

#include <algorithm>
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
  }
  return err.str();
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
      objects_.push_back(o);
      used.push_back(true);
      continue;
    }
    if (t.stamp_ns >= objects_[match].last.stamp_ns) objects_[match].last = t;
    used[match] = true;
  }
  objects_.erase(std::remove_if(objects_.begin(), objects_.end(),
                                [&](const KnownObject& o) {
                                  const double pardoned_s =
                                      o.pardoned_ns < 0
                                          ? AgeS(o, now_ns)
                                          : 1e-9 * static_cast<double>(now_ns - o.pardoned_ns);
                                  return !o.blacklisted &&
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
