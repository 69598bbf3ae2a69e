#include "magpie/camera/camera_component.hpp"

#include <chrono>
#include <cstring>

#include "magpie/runtime/msg_convert.hpp"

namespace magpie::camera {
using runtime::CallbackReturn;

CallbackReturn CameraComponent::OnConfigure() {
  source_options_.path = DeclareParameter<std::string>(
      "source_path", "", {"video file or image-sequence pattern (frames/%04d.png)", "", {}, {}, {}});
  source_options_.rate_hz = DeclareParameter<double>(
      "rate_hz", 0.0, {"frame rate; 0: the file's own (videos)", "Hz", 0.0, 1000.0, {}});
  source_options_.encoding = DeclareParameter<std::string>(
      "encoding", "rgb8", {"published image encoding", "", {}, {}, {"rgb8", "mono8"}});
  source_options_.loop = DeclareParameter<bool>("loop", false, {"start the file again at its end", "", {}, {}, {}});
  const std::string calibration_file = DeclareParameter<std::string>(
      "camera_info_file", "", {"ROS camera_info YAML of this camera (camera_calibration's output)", "", {}, {}, {}});
  frame_id_ = DeclareParameter<std::string>(
      "frame_id", agent_id() + "/camera", {"header.frame_id of images and camera infos", "", {}, {}, {}});
  decode_wait_s_ = DeclareParameter<double>(
      "decode_wait_s", 1.0, {"longest a tick waits for the decoder before it is counted late", "s", 0.0, 10.0, {}});
  if (source_options_.path.empty()) {
    throw runtime::ParameterError("source_path: empty, expected a video file or an image-sequence pattern");
  }
  if (calibration_file.empty()) {
    throw runtime::ParameterError("camera_info_file: empty, expected the camera's ROS camera_info YAML");
  }
  std::string error;
  if (!LoadCameraCalibration(calibration_file, &calibration_, &error)) throw runtime::ParameterError(error);
  source_ = OpenFileSource(source_options_, &error);
  if (!source_) throw runtime::ParameterError("source_path: " + error);
  if (static_cast<uint32_t>(source_->width()) != calibration_.width ||
      static_cast<uint32_t>(source_->height()) != calibration_.height) {
    throw runtime::ParameterError(
        "camera_info_file: " + calibration_file + " is for " + std::to_string(calibration_.width) +
        "x" + std::to_string(calibration_.height) + ", the frames of " + source_options_.path +
        " are " + std::to_string(source_->width()) + "x" + std::to_string(source_->height()));
  }
  rate_hz_ = source_->rate_hz();
  info_.header().frame_id(frame_id_);
  info_.width(calibration_.width);
  info_.height(calibration_.height);
  info_.distortion_model(calibration_.distortion_model);
  info_.d() = calibration_.d;
  info_.k() = calibration_.k;
  info_.r() = calibration_.r;
  info_.p() = calibration_.p;
  image_.header().frame_id(frame_id_);
  image_.width(calibration_.width);
  image_.height(calibration_.height);
  image_.encoding(source_options_.encoding);
  const uint32_t channels = source_options_.encoding == "mono8" ? 1 : 3;
  image_.step(calibration_.width * channels);
  image_.data().resize(static_cast<size_t>(image_.step()) * calibration_.height);
  image_pub_ = CreatePublisher<sensor_msgs::msg::Image>(AgentTopic("camera/image_raw"), "sensor");
  info_pub_ = CreatePublisher<sensor_msgs::msg::CameraInfo>(AgentTopic("camera/camera_info"), "latched");
  log().Info() << source_options_.path << ": " << source_->width() << "x" << source_->height() << " at "
               << rate_hz_ << " Hz, " << source_options_.encoding;
  return CallbackReturn::kSuccess;
}

CallbackReturn CameraComponent::OnActivate() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = false;
  }
  decoder_ = std::thread([this] { DecodeLoop(); });
  timer_ = CreateTimer(1.0 / rate_hz_, [this] { Tick(); });
  return CallbackReturn::kSuccess;
}

void CameraComponent::DecodeLoop() {
  for (;;) {
    Frame frame;
    std::string error;
    const bool ok = source_->Next(&frame, &error);
    std::unique_lock<std::mutex> lock(mutex_);
    if (!ok) {
      source_done_ = true;
      source_error_ = error;
      cv_.notify_all();
      return;
    }
    cv_.wait(lock, [this] { return stop_ || !ready_; });  // one frame ahead
    if (stop_) return;
    ready_ = std::move(frame);
    cv_.notify_all();
  }
}

void CameraComponent::Tick() {
  std::optional<Frame> frame;
  {
    std::unique_lock<std::mutex> lock(mutex_);
    const bool got = cv_.wait_for(lock, std::chrono::duration<double>(decode_wait_s_),
                                  [this] { return ready_.has_value() || source_done_; });
    if (ready_) {
      frame = std::move(ready_);
      ready_.reset();
      cv_.notify_all();
    } else if (source_done_) {
      if (!counters_.ended) {
        counters_.ended = true;
        if (source_error_.empty()) {
          log().Info() << "end of " << source_options_.path << " after " << counters_.published << " frames";
        } else {
          log().Error() << source_error_;
        }
      }
      return;
    } else if (!got) {
      ++counters_.late;
      return;
    }
  }
  const int64_t now = NowNs();
  // The image is filled in a sample lent by the publisher: the detector in this container gets
  // it without another copy, and its buffer comes back for a later frame.
  auto out = image_pub_->Loan();
  if (out->data().size() != image_.data().size()) *out = image_;  // sizes, encoding, frame id
  runtime::SetStampNs(out->header().stamp(), now);
  runtime::SetStampNs(info_.header().stamp(), now);
  const cv::Mat& m = frame->image;
  const size_t row = out->step();
  for (int y = 0; y < m.rows; ++y) std::memcpy(out->data().data() + y * row, m.ptr(y), row);
  info_pub_->Publish(info_);
  image_pub_->Publish(std::move(out));
  std::lock_guard<std::mutex> lock(mutex_);
  ++counters_.published;
}

void CameraComponent::StopDecoder() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  if (decoder_.joinable()) decoder_.join();
}

CallbackReturn CameraComponent::OnDeactivate() {
  timer_.reset();
  StopDecoder();
  const CameraCounters c = counters();
  log().Info() << c.published << " images published, " << c.late << " ticks late"
               << (c.ended ? ", source ended" : "");
  return CallbackReturn::kSuccess;
}

CallbackReturn CameraComponent::OnCleanup() {
  StopDecoder();
  source_.reset();
  image_pub_.reset();
  info_pub_.reset();
  return CallbackReturn::kSuccess;
}

CameraCounters CameraComponent::counters() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return counters_;
}

}  // namespace magpie::camera
