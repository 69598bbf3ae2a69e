// What an agent remembers about the objects it has seen, in world coordinates: the latest track of
// each, grasp failures and the blacklist. Tracks are associated to remembered objects by track id
// first, then by colour within match_radius_m (a new track of the same object, e.g. after it left
// the view, keeps its failure count and blacklisting).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "magpie/mission/types.hpp"

namespace magpie::mission {

struct ObjectMemoryOptions {
  double match_radius_m = 1.0;   // re-association radius (same colour), (0, 20] m
  double forget_after_s = 120.0; // forget objects not seen this long (not blacklisted), (0, 1e4] s
  int max_failures = 3;          // blacklist an object after this many failed attempts, [1, 100]
  // Turn rate of moving objects (TrackedObject::turn_rate_radps), for servoing's prediction: the
  // heading change of the track velocity over turn_baseline_s (a longer baseline than one
  // camera frame averages the velocity noise: at 1.4 m/s a 0.05 m/s velocity error is 0.036 rad
  // of heading), low-passed with turn_filter_tau_s, clamped to max_turn_rate_radps, and 0 below
  // turn_min_speed_mps (the heading of a slow object is noise).
  double turn_baseline_s = 0.5;       // [0, 5] s; 0 = no turn-rate estimate
  double turn_filter_tau_s = 0.3;     // [0, 10] s
  double max_turn_rate_radps = 1.0;   // [0, 10] rad/s
  double turn_min_speed_mps = 0.3;    // [0, 10] m/s

  std::string Validate() const;
  bool IsValid() const { return Validate().empty(); }
};

struct KnownObject {
  int id = 0;                // local id, never reused
  TrackedObject last;        // latest estimate (its stamp is when it was last seen)
  int failures = 0;
  bool blacklisted = false;
  int64_t yielded_until_ns = 0;  // given up to a peer's better claim until then
  int pardons = 0;               // times taken off the blacklist for another round
  int64_t pardoned_ns = -1;      // when last pardoned: not forgotten before forget_after_s of it
  // Recent track velocities (stamp, v_xy) for the turn rate, oldest first, spanning about
  // turn_baseline_s.
  std::vector<std::pair<int64_t, Eigen::Vector2d>> velocity_history;
  // Known from a lost team member's last claim, not (yet) seen by this agent: never forgotten
  // by age (it is revisited once the sweep is done); cleared when a track is associated.
  bool inherited = false;
};

class ObjectMemory {
 public:
  explicit ObjectMemory(const ObjectMemoryOptions& options = ObjectMemoryOptions())
      : options_(options) {}

  // Associates the tracks (already filtered for validity by the caller) and forgets stale objects.
  void Update(const std::vector<TrackedObject>& tracks, int64_t now_ns);

  KnownObject* Find(int id);
  const KnownObject* Find(int id) const;
  // Seconds since the object was last detected: now - stamp + time_since_update.
  static double AgeS(const KnownObject& o, int64_t now_ns);
  // True when the object was detected within max_age_s of now; *track gets its latest estimate.
  bool Fresh(int id, int64_t now_ns, double max_age_s, TrackedObject* track = nullptr) const;
  // Counts a failed attempt; returns true when this blacklists the object.
  bool RecordFailure(int id);
  void Remove(int id);  // delivered (or vanished)
  // An object a lost team member had claimed but not picked (its claim's position and colour,
  // as of `stamp_ns`): remembered as not seen by us (stale, so no pick-up starts from it) and
  // kept until visited. An object already remembered within match_radius_m (same colour) is
  // marked instead. Returns its id.
  int Inherit(const Eigen::Vector3d& p_WO, const std::string& color, int64_t stamp_ns);
  // Takes every blacklisted object off the blacklist with its failures reset (another round of
  // attempts, e.g. once the sweep is done: a paint layer defeats the magnet only at times).
  // Returns how many.
  int Pardon(int64_t now_ns);

  const std::vector<KnownObject>& objects() const { return objects_; }
  int CountActive() const;  // not blacklisted
  int CountBlacklisted() const;

 private:
  // Sets t->turn_rate_radps from o's velocity history and appends t's velocity to it.
  void UpdateTurnRate(KnownObject* o, TrackedObject* t) const;

  ObjectMemoryOptions options_;
  std::vector<KnownObject> objects_;
  int next_id_ = 1;
};

}  // namespace magpie::mission
