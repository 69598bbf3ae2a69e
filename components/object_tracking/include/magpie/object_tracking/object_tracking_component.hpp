// object_tracking: the thin DDS adapter around magpie::perception::Tracker.
//
//   in:  rt/<a>/object_detections (magpie_msgs/ObjectDetections, "sensor"): position_world and
//        colour of each detection, header.stamp as the measurement time
//   out: rt/<a>/object_tracks     (magpie_msgs/ObjectTracks, "sensor"), one message per
//        detections message: every live track (tentative and confirmed, confirmed first if more
//        than 64), header.stamp = the detections' stamp, frame_id "world".
//
// Each detections message is one Tracker::Update (an empty one counts as a miss for every
// track). A message whose stamp goes backwards is rejected by the tracker and counted; nothing
// is published for it. Parameters: the TrackerOptions fields (README.md).
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "magpie/perception/tracker.hpp"
#include "magpie/runtime/component.hpp"
#include "magpie_msgs/msg/object_detections.hpp"
#include "magpie_msgs/msg/object_tracks.hpp"

namespace magpie::perception {

struct ObjectTrackingCounters {
  uint64_t messages = 0;           // ObjectDetections received
  uint64_t rejected_messages = 0;  // stamp earlier than the previous one (Tracker rejected)
  uint64_t published = 0;          // ObjectTracks published
  uint64_t truncated = 0;          // tracks beyond the message's 64 left out
};

class ObjectTrackingComponent : public runtime::Component {
public:
  const ObjectTrackingCounters& counters() const { return counters_; }
  // nullptr before configure.
  const Tracker* tracker() const { return tracker_.get(); }

protected:
  runtime::CallbackReturn OnConfigure() override;
  runtime::CallbackReturn OnCleanup() override;

private:
  void OnDetections(const magpie_msgs::msg::ObjectDetections& m);

  std::unique_ptr<Tracker> tracker_;
  ObjectTrackingCounters counters_;
  int64_t last_log_ns_ = INT64_MIN;
  std::vector<TrackerDetection> detections_;  // reused
  magpie_msgs::msg::ObjectTracks message_;    // reused
  std::shared_ptr<runtime::Publisher<magpie_msgs::msg::ObjectTracks>> tracks_pub_;
  std::shared_ptr<runtime::Subscription<magpie_msgs::msg::ObjectDetections>> detections_sub_;
};

}  // namespace magpie::perception
