// magpie_camera: a camera driver component. Publishes exactly what the simulator publishes, so
// the stack cannot tell them apart, plus the ROS camera convention of one CameraInfo per image:
//   out: rt/<a>/camera/image_raw   (sensor_msgs/Image, "sensor"), every 1 / rate_hz
//        rt/<a>/camera/camera_info (sensor_msgs/CameraInfo, "latched"), with every image, the
//        same header (stamp, frame_id)
// Frames come from a FrameSource (frame_source.hpp; today the file source: a video or an image
// sequence) decoded on the component's own thread, one frame ahead; the timer publishes the next
// frame in order, waiting for the decoder at most `decode_wait_s` (then the tick is counted
// late and skipped). Stamps: the container's clock when the frame is published (a file has no
// exposure time; simulated time in a simulation). Calibration: a ROS camera_info YAML file whose
// size must match the frames. Parameters: docs/hardware.md "Camera".
#pragma once

#include <condition_variable>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include "magpie/camera/camera_calibration.hpp"
#include "magpie/camera/frame_source.hpp"
#include "magpie/runtime/component.hpp"
#include "sensor_msgs/msg/camera_info.hpp"
#include "sensor_msgs/msg/image.hpp"

namespace magpie::camera {

struct CameraCounters {
  uint64_t published = 0;  // images (each with its CameraInfo)
  uint64_t late = 0;       // ticks with no decoded frame within decode_wait_s
  bool ended = false;      // the source ran out (no loop)
};

class CameraComponent : public runtime::Component {
 public:
  CameraCounters counters() const;

 protected:
  runtime::CallbackReturn OnConfigure() override;
  runtime::CallbackReturn OnActivate() override;
  runtime::CallbackReturn OnDeactivate() override;
  runtime::CallbackReturn OnCleanup() override;

 private:
  void Tick();
  void DecodeLoop();
  void StopDecoder();

  FileSourceOptions source_options_;
  CameraCalibration calibration_;
  std::string frame_id_;
  double rate_hz_ = 0.0, decode_wait_s_ = 1.0;
  std::unique_ptr<FrameSource> source_;
  std::shared_ptr<runtime::Publisher<sensor_msgs::msg::Image>> image_pub_;
  std::shared_ptr<runtime::Publisher<sensor_msgs::msg::CameraInfo>> info_pub_;
  std::shared_ptr<runtime::Timer> timer_;
  sensor_msgs::msg::CameraInfo info_;
  sensor_msgs::msg::Image image_;  // the frame's fields (sizes, encoding, frame id): copied into the first loan

  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::optional<Frame> ready_;  // decoded, not yet published
  bool stop_ = false, source_done_ = false;
  std::string source_error_;
  std::thread decoder_;
  CameraCounters counters_;
};

}  // namespace magpie::camera
