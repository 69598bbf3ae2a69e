#include "magpie/perception/tracker.hpp"

#include <cmath>
#include <map>
#include <random>
#include <set>

#include <gtest/gtest.h>

#include <cstdio>

namespace magpie::perception {
namespace {

constexpr std::int64_t kNsPerS = 1000000000;

const Track* FindTrack(const Tracker& t, std::uint64_t id) {
  for (const Track& tr : t.tracks()) {
    if (tr.id == id) return &tr;
  }
  return nullptr;
}

// A disc moving at constant speed, detected at 10 Hz with 3 cm noise and 20 % missed frames.
double RunMovingDisc(double speed_kmh, TrackerOptions options = TrackerOptions(),
                     double noise_m = 0.03, double max_velocity_error = 0.1) {
  const double speed = speed_kmh / 3.6;
  const Eigen::Vector2d dir = Eigen::Vector2d(3.0, 1.0).normalized();
  Tracker tracker(options);
  std::mt19937 rng(static_cast<unsigned>(speed_kmh * 100));
  std::normal_distribution<double> noise(0.0, noise_m);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::set<std::uint64_t> ids;
  double max_late_velocity_error = 0.0;
  for (int k = 0; k <= 300; ++k) {  // 30 s
    const double t = 0.1 * k;
    const Eigen::Vector2d p = Eigen::Vector2d(5.0, -2.0) + speed * t * dir;
    std::vector<TrackerDetection> dets;
    if (k < 5 || u(rng) > 0.2) {
      TrackerDetection d;
      d.p_W = Eigen::Vector3d(p.x() + noise(rng), p.y() + noise(rng), 0.02 + noise(rng));
      d.color = "yellow";
      dets.push_back(d);
    }
    EXPECT_TRUE(tracker.Update(static_cast<std::int64_t>(k) * kNsPerS / 10, dets));
    for (const Track& tr : tracker.tracks()) ids.insert(tr.id);
    if (t >= 10.0) {
      EXPECT_EQ(tracker.tracks().size(), 1u);
      if (tracker.tracks().size() != 1u) return 1e9;
      const Track& tr = tracker.tracks()[0];
      EXPECT_EQ(tr.state, TrackState::kConfirmed);
      EXPECT_EQ(tr.color, "yellow");
      max_late_velocity_error = std::max(max_late_velocity_error, (tr.v_W - speed * dir).norm());
      EXPECT_LT((tr.p_W.head<2>() - p).norm(), 0.1);
    }
  }
  EXPECT_EQ(ids.size(), 1u) << "the disc must keep one track id";
  EXPECT_LE(max_late_velocity_error, max_velocity_error);
  return max_late_velocity_error;
}

TEST(Tracker, MovingDisc1KmhKeepsOneIdAndVelocity) { RunMovingDisc(1.0); }
TEST(Tracker, MovingDisc5KmhKeepsOneIdAndVelocity) { RunMovingDisc(5.0); }
// The mission's setting (bringup/common.yaml: accel_std_mps2 1.0, so that the velocity follows
// turning discs): with the fused detections' noise (~1 cm at sweep altitude on the true pose,
// docs/perception.md) the velocity error stays within 0.1 m/s; with 3 cm it is up to ~0.2 m/s
// on a straight line, the price of the faster response.
TEST(Tracker, MovingDiscsKeepIdAndVelocityWithTheMissionsProcessNoise) {
  TrackerOptions o;
  o.accel_std_mps2 = 1.0;
  const double e1 = RunMovingDisc(1.0, o, 0.01), e5 = RunMovingDisc(5.0, o, 0.01);
  const double n1 = RunMovingDisc(1.0, o, 0.03, 0.25), n5 = RunMovingDisc(5.0, o, 0.03, 0.25);
  std::printf("max velocity error, 1 cm noise: 1 km/h %.3f, 5 km/h %.3f m/s; 3 cm: %.3f, %.3f\n",
              e1, e5, n1, n5);
}

TEST(Tracker, ConfirmsAfterMOfNAndDeletesAfterMisses) {
  TrackerOptions o;
  o.confirm_hits = 3;
  o.confirm_window = 5;
  o.max_misses = 4;
  o.max_coast_s = 100.0;
  Tracker tracker(o);
  ASSERT_TRUE(tracker.ok());
  TrackerDetection d;
  d.p_W = Eigen::Vector3d(1, 2, 0);
  d.color = "red";
  std::vector<std::uint64_t> assigned;
  std::int64_t t = 0;
  ASSERT_TRUE(tracker.Update(t, {d}, &assigned));
  const std::uint64_t id = assigned[0];
  EXPECT_EQ(tracker.tracks()[0].state, TrackState::kTentative);
  tracker.Update(t += kNsPerS / 10, {});
  tracker.Update(t += kNsPerS / 10, {d});
  EXPECT_EQ(tracker.tracks()[0].state, TrackState::kTentative);
  tracker.Update(t += kNsPerS / 10, {d}, &assigned);  // 3 hits in the last 4 updates
  EXPECT_EQ(assigned[0], id);
  EXPECT_EQ(tracker.tracks()[0].state, TrackState::kConfirmed);
  for (int k = 0; k < 3; ++k) tracker.Update(t += kNsPerS / 10, {});
  ASSERT_EQ(tracker.tracks().size(), 1u);  // 3 misses: kept
  tracker.Update(t += kNsPerS / 10, {});
  EXPECT_TRUE(tracker.tracks().empty());  // 4th miss: deleted
  EXPECT_EQ(tracker.stats().tracks_deleted, 1u);
}

TEST(Tracker, TentativeTrackDeletedWhenItCannotConfirm) {
  Tracker tracker;  // M = 3 of N = 5
  TrackerDetection d;
  d.p_W = Eigen::Vector3d(0, 0, 0);
  d.color = "red";
  tracker.Update(0, {d});
  tracker.Update(kNsPerS / 10, {});
  tracker.Update(2 * kNsPerS / 10, {});
  ASSERT_EQ(tracker.tracks().size(), 1u);
  tracker.Update(3 * kNsPerS / 10, {});  // 3 misses > N - M = 2
  EXPECT_TRUE(tracker.tracks().empty());
}

TEST(Tracker, DeletesAfterTimeout) {
  TrackerOptions o;
  o.max_coast_s = 1.0;
  o.confirm_hits = 1;
  Tracker tracker(o);
  TrackerDetection d;
  d.p_W = Eigen::Vector3d(0, 0, 0);
  d.color = "red";
  tracker.Update(0, {d});
  tracker.Update(kNsPerS / 2, {});
  EXPECT_EQ(tracker.tracks().size(), 1u);
  tracker.Update(kNsPerS + kNsPerS / 2, {});
  EXPECT_TRUE(tracker.tracks().empty());
}

TEST(Tracker, KeepsIdsThroughMissedFrames) {
  Tracker tracker;
  TrackerDetection d;
  d.color = "green";
  std::uint64_t id = 0;
  for (int k = 0; k < 60; ++k) {
    const double t = 0.1 * k;
    d.p_W = Eigen::Vector3d(0.2 * t, 0.0, 0.0);
    // Frames 20..34 (1.5 s) missing entirely.
    std::vector<TrackerDetection> dets;
    if (k < 20 || k >= 35) dets.push_back(d);
    std::vector<std::uint64_t> a;
    tracker.Update(static_cast<std::int64_t>(k) * kNsPerS / 10, dets, &a);
    if (!a.empty()) {
      if (id == 0) id = a[0];
      EXPECT_EQ(a[0], id) << "frame " << k;
    }
  }
  EXPECT_EQ(tracker.stats().tracks_created, 1u);
}

// Two same-coloured discs crossing each other: the constant-velocity prediction keeps the ids.
TEST(Tracker, CrossingObjectsKeepIds) {
  Tracker tracker;
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.02);
  std::map<int, std::uint64_t> id_of;  // object -> track id
  for (int k = 0; k <= 100; ++k) {
    const double t = 0.1 * k;
    // Cross at t = 5 s at (0, 0), each moving at 0.5 m/s, paths 90 degrees apart.
    const Eigen::Vector3d a(-2.5 + 0.5 * t, 0.0, 0.0), b(0.0, -2.5 + 0.5 * t, 0.0);
    std::vector<TrackerDetection> dets(2);
    dets[0].p_W = a + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    dets[1].p_W = b + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    dets[0].color = dets[1].color = "red";
    if (k % 2) std::swap(dets[0], dets[1]);  // detection order carries no identity
    std::vector<std::uint64_t> assigned;
    ASSERT_TRUE(tracker.Update(static_cast<std::int64_t>(k) * kNsPerS / 10, dets, &assigned));
    // At the crossing instant itself the two detections are indistinguishable.
    if ((a - b).norm() < 0.15) continue;
    for (int j = 0; j < 2; ++j) {
      const int object = ((k % 2) ? 1 - j : j);
      if (!id_of.count(object)) id_of[object] = assigned[j];
      EXPECT_EQ(assigned[j], id_of[object]) << "frame " << k << " object " << object;
    }
  }
  EXPECT_NE(id_of[0], id_of[1]);
  EXPECT_EQ(tracker.stats().tracks_created, 2u);
}

TEST(Tracker, DifferentColoursNeverAssociate) {
  Tracker tracker;
  TrackerDetection r, g;
  r.p_W = g.p_W = Eigen::Vector3d(1, 1, 0);
  r.color = "red";
  g.color = "green";
  std::vector<std::uint64_t> a1, a2;
  tracker.Update(0, {r}, &a1);
  tracker.Update(kNsPerS / 10, {g}, &a2);
  EXPECT_NE(a1[0], a2[0]);
  ASSERT_NE(FindTrack(tracker, a1[0]), nullptr);
  EXPECT_EQ(FindTrack(tracker, a1[0])->color, "red");
  EXPECT_EQ(FindTrack(tracker, a2[0])->color, "green");
}

TEST(Tracker, EuclideanGatingMode) {
  TrackerOptions o;
  o.use_mahalanobis = false;
  o.gate_distance_m = 0.3;
  Tracker tracker(o);
  TrackerDetection d;
  d.color = "red";
  d.p_W = Eigen::Vector3d(0, 0, 0);
  std::vector<std::uint64_t> a, b, c;
  tracker.Update(0, {d}, &a);
  d.p_W.x() = 0.2;
  tracker.Update(kNsPerS / 10, {d}, &b);
  d.p_W.x() = 1.0;  // beyond the gate
  tracker.Update(2 * kNsPerS / 10, {d}, &c);
  EXPECT_EQ(a[0], b[0]);
  EXPECT_NE(b[0], c[0]);
}

TEST(Tracker, RejectsBadInputAndCountsIt) {
  Tracker tracker;
  TrackerDetection d;
  d.color = "red";
  d.p_W = Eigen::Vector3d(std::nan(""), 0, 0);
  TrackerDetection no_color;
  std::vector<std::uint64_t> a;
  ASSERT_TRUE(tracker.Update(kNsPerS, {d, no_color}, &a));
  EXPECT_EQ(a, (std::vector<std::uint64_t>{0, 0}));
  EXPECT_EQ(tracker.stats().rejected_detections, 2u);
  EXPECT_TRUE(tracker.tracks().empty());
  EXPECT_FALSE(tracker.Update(kNsPerS / 2, {}));  // stamp backwards
  EXPECT_EQ(tracker.stats().rejected_updates, 1u);
}

TEST(TrackerOptions, ValidateNamesField) {
  TrackerOptions o;
  EXPECT_TRUE(o.IsValid());
  o.confirm_hits = 7;
  EXPECT_NE(o.Validate().find("confirm_hits"), std::string::npos);
  o = TrackerOptions();
  o.gate_mahalanobis2 = std::nan("");
  EXPECT_NE(o.Validate().find("gate_mahalanobis2"), std::string::npos);
  EXPECT_FALSE(Tracker(o).ok());
}

}  // namespace
}  // namespace magpie::perception
