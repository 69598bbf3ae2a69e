#include "magpie/object_tracking/object_tracking_component.hpp"

#include "magpie/runtime/msg_convert.hpp"

#include <algorithm>

namespace magpie::perception {
namespace {

using runtime::CallbackReturn;

constexpr size_t kMaxTracksPerMessage = 64;  // ObjectTracks.idl: sequence<..., 64>

using runtime::StampNs;

}  // namespace

CallbackReturn ObjectTrackingComponent::OnConfigure() {
  TrackerOptions o;
  o.accel_std_mps2 = DeclareParameter<double>(
      "accel_std_mps2", o.accel_std_mps2,
      {"white horizontal acceleration noise of the constant-velocity model",
       "m/s^2",
       1e-9,
       100.0,
       {}});
  o.z_std_m_per_sqrt_s =
      DeclareParameter<double>("z_std_m_per_sqrt_s", o.z_std_m_per_sqrt_s,
                               {"vertical position random walk", "m/sqrt(s)", 0.0, 100.0, {}});
  o.measurement_std_m =
      DeclareParameter<double>("measurement_std_m", o.measurement_std_m,
                               {"detection position standard deviation", "m", 1e-9, 100.0, {}});
  o.initial_velocity_std_mps = DeclareParameter<double>(
      "initial_velocity_std_mps", o.initial_velocity_std_mps,
      {"prior velocity standard deviation of a new track", "m/s", 1e-9, 100.0, {}});
  o.use_mahalanobis = DeclareParameter<bool>(
      "use_mahalanobis", o.use_mahalanobis,
      {"gate and cost on the squared Mahalanobis distance (false: Euclidean)", "", {}, {}, {}});
  o.gate_mahalanobis2 = DeclareParameter<double>(
      "gate_mahalanobis2", o.gate_mahalanobis2,
      {"max squared Mahalanobis distance of an association (chi2, 3 dof)", "", 1e-9, 1e6, {}});
  o.gate_distance_m =
      DeclareParameter<double>("gate_distance_m", o.gate_distance_m,
                               {"max Euclidean innovation of an association", "m", 1e-9, 1e3, {}});
  o.confirm_hits = DeclareParameter<int>(
      "confirm_hits", o.confirm_hits,
      {"hits among the last confirm_window updates that confirm a track", "", 1, 64, {}});
  o.confirm_window = DeclareParameter<int>("confirm_window", o.confirm_window,
                                           {"updates considered for confirmation", "", 1, 64, {}});
  o.max_misses = DeclareParameter<int>(
      "max_misses", o.max_misses,
      {"consecutive updates without a detection before a track is deleted", "", 1, 10000, {}});
  o.max_coast_s = DeclareParameter<double>(
      "max_coast_s", o.max_coast_s,
      {"time without a detection before a track is deleted", "s", 1e-9, 1e4, {}});
  if (std::string e = o.Validate(); !e.empty()) throw runtime::ParameterError(e);
  tracker_ = std::make_unique<Tracker>(o);
  if (!tracker_->ok()) throw runtime::ParameterError(tracker_->error());
  counters_ = ObjectTrackingCounters();

  tracks_pub_ =
      CreatePublisher<magpie_msgs::msg::ObjectTracks>(AgentTopic("object_tracks"), "sensor");
  detections_sub_ = CreateSubscription<magpie_msgs::msg::ObjectDetections>(
      AgentTopic("object_detections"), "sensor",
      [this](const magpie_msgs::msg::ObjectDetections& m) { OnDetections(m); });
  return CallbackReturn::kSuccess;
}

CallbackReturn ObjectTrackingComponent::OnCleanup() {
  detections_sub_.reset();
  tracks_pub_.reset();
  tracker_.reset();
  return CallbackReturn::kSuccess;
}

void ObjectTrackingComponent::OnDetections(const magpie_msgs::msg::ObjectDetections& m) {
  ++counters_.messages;
  const int64_t stamp = StampNs(m.header().stamp());
  detections_.clear();
  for (const auto& d : m.detections()) {
    TrackerDetection t;
    t.p_W = Eigen::Vector3d(d.position_world().x(), d.position_world().y(), d.position_world().z());
    t.color = d.color();
    detections_.push_back(std::move(t));  // zero covariance: measurement_std_m
  }
  if (!tracker_->Update(stamp, detections_)) {
    ++counters_.rejected_messages;
    const int64_t now = NowNs();
    if (last_log_ns_ == INT64_MIN || now - last_log_ns_ >= runtime::kNsPerS) {
      last_log_ns_ = now;
      log().Warn() << "detections at " << runtime::NsToS(stamp)
                   << " s rejected: stamp before the previous update ("
                   << counters_.rejected_messages << " so far)";
    }
    return;
  }
  message_.header().stamp(m.header().stamp());
  message_.header().frame_id("world");
  auto& out = message_.tracks();
  out.clear();
  // Confirmed tracks first (the mission uses only those), then tentative, each in id order.
  for (const bool confirmed : {true, false}) {
    for (const perception::Track& t : tracker_->tracks()) {
      if ((t.state == TrackState::kConfirmed) != confirmed) continue;
      if (out.size() == kMaxTracksPerMessage) {
        ++counters_.truncated;
        continue;
      }
      magpie_msgs::msg::ObjectTrack o;
      o.id(static_cast<uint32_t>(t.id));
      o.color(t.color);
      o.confirmed(confirmed);
      o.position().x(t.p_W.x());
      o.position().y(t.p_W.y());
      o.position().z(t.p_W.z());
      o.velocity().x(t.v_W.x());
      o.velocity().y(t.v_W.y());
      o.velocity().z(0.0);
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) o.position_covariance()[3 * r + c] = t.covariance(r, c);
      }
      o.hits(static_cast<uint32_t>(t.hits));
      o.time_since_update(runtime::NsToS(stamp - t.last_hit_ns));
      out.push_back(std::move(o));
    }
  }
  if (tracks_pub_->Publish(message_)) ++counters_.published;
}

}  // namespace magpie::perception
