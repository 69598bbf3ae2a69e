// object_detection: the thin DDS adapter around magpie::perception::Detector.
//
//   in:  rt/<a>/camera/image_raw   (sensor_msgs/Image, "sensor")
//        rt/<a>/camera/camera_info (sensor_msgs/CameraInfo, "latched": the Detector is built
//                                   when it arrives and rebuilt when the intrinsics change)
//        rt/<a>/odometry           (nav_msgs/Odometry, "sensor": T_WB, base_link in world ENU;
//                                   kept for pose_buffer_s and interpolated at the image stamp)
//   out: rt/<a>/object_detections  (magpie_msgs/ObjectDetections, "sensor"), one message per
//                                   accepted image (possibly with no detections, so the tracker
//                                   sees misses), stamped with the image's stamp.
//
// Images are skipped (and counted) when no CameraInfo has arrived, when no pose lies within
// max_pose_age_s of the image stamp, or when the image is malformed (Detector::Detect rejects
// it: encoding not rgb8/bgr8, zero size, step or data size mismatch); malformed images are
// logged at most once per second. Parameters: see README.md.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "magpie/object_detection/pose_buffer.hpp"
#include "magpie/perception/camera_model.hpp"
#include "magpie/perception/color_table.hpp"
#include "magpie/perception/detector.hpp"
#include "magpie/runtime/component.hpp"
#include "magpie_msgs/msg/object_detections.hpp"
#include "nav_msgs/msg/odometry.hpp"
#include "sensor_msgs/msg/camera_info.hpp"
#include "sensor_msgs/msg/image.hpp"

namespace magpie::perception {

// What the adapter counted (the Detector's own counters are in detector()->stats()).
struct ObjectDetectionCounters {
  uint64_t images = 0;                  // images received
  uint64_t published = 0;               // ObjectDetections messages published
  uint64_t detections = 0;              // detections published (sum over messages)
  uint64_t skipped_no_camera_info = 0;  // images before any valid CameraInfo
  uint64_t skipped_no_pose = 0;         // no odometry within max_pose_age_s of the stamp
  uint64_t rejected_images = 0;         // malformed images (the Detector rejected them)
  uint64_t truncated = 0;               // detections beyond the message's 64 dropped
  uint64_t camera_infos = 0;            // CameraInfo samples received
  uint64_t rejected_camera_infos = 0;   // unsupported model or invalid intrinsics
  uint64_t detector_builds = 0;         // Detector (re)constructions
  uint64_t rejected_odometry = 0;       // non-finite pose or non-unit quaternion
};

// CameraInfo -> intrinsics: K, width, height and plumb_bob D (k1 k2 p1 p2 k3; fewer
// coefficients are zero-padded; an empty model string with an all-zero or empty D is accepted as
// undistorted). Returns "" or a message naming the field.
std::string IntrinsicsFromCameraInfo(const sensor_msgs::msg::CameraInfo& info,
                                     CameraIntrinsics* camera);

class ObjectDetectionComponent : public runtime::Component {
public:
  const ObjectDetectionCounters& counters() const { return counters_; }
  // nullptr until a valid CameraInfo arrived.
  const Detector* detector() const { return detector_.get(); }
  const Eigen::Isometry3d& T_BC() const { return T_BC_; }

protected:
  runtime::CallbackReturn OnConfigure() override;
  runtime::CallbackReturn OnCleanup() override;

private:
  void OnCameraInfo(const sensor_msgs::msg::CameraInfo& info);
  void OnOdometry(const nav_msgs::msg::Odometry& odometry);
  void OnImage(const sensor_msgs::msg::Image& image);
  // True at most once per second of the component's clock per `last_ns` slot.
  bool Throttle(int64_t* last_ns) const;

  // Parameters.
  ColorTable colors_;
  DetectorOptions options_;
  Eigen::Isometry3d T_BC_ = Eigen::Isometry3d::Identity();
  int64_t max_pose_age_ns_ = 0;

  std::unique_ptr<Detector> detector_;
  std::optional<CameraIntrinsics> camera_;
  PoseBuffer poses_;
  ObjectDetectionCounters counters_;
  int64_t last_image_log_ns_ = INT64_MIN;
  int64_t last_pose_log_ns_ = INT64_MIN;
  int64_t last_info_log_ns_ = INT64_MIN;

  std::shared_ptr<runtime::Publisher<magpie_msgs::msg::ObjectDetections>> detections_pub_;
  std::shared_ptr<runtime::Subscription<sensor_msgs::msg::Image>> image_sub_;
  std::shared_ptr<runtime::Subscription<sensor_msgs::msg::CameraInfo>> info_sub_;
  std::shared_ptr<runtime::Subscription<nav_msgs::msg::Odometry>> odometry_sub_;
  magpie_msgs::msg::ObjectDetections message_;  // reused
  std::vector<Detection> detections_;           // reused
};

}  // namespace magpie::perception
