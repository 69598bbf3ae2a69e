// Where a camera driver's frames come from. A FrameSource hands out decoded frames in order;
// the component (component/) stamps and publishes them. Pure C++ on OpenCV types.
//
// FileSource: a video file or an image sequence (any file OpenCV reads: "flight.mkv",
// "frames/%04d.png" as a printf pattern), for tests, replays and bench work without a camera.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

namespace magpie::camera {

struct Frame {
  cv::Mat image;               // rows x cols, CV_8UC3 in RGB order (rgb8) or CV_8UC1 (mono8)
  std::string encoding;        // sensor_msgs/Image encoding: "rgb8" or "mono8"
  uint64_t index = 0;          // 0, 1, 2, ... in the source's order
  int64_t source_time_ns = 0;  // the frame's time in the source: index / rate for files
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  // The next frame; false at the end (error empty) or on a failure (*error says which).
  virtual bool Next(Frame* frame, std::string* error) = 0;
  virtual double rate_hz() const = 0;  // nominal frame rate
  virtual int width() const = 0;       // px
  virtual int height() const = 0;
};

struct FileSourceOptions {
  std::string path;              // video file or image-sequence pattern
  double rate_hz = 0.0;          // frames per second; 0: the file's own (a video's fps), required
                                 // for image sequences, (0, 1000]
  std::string encoding = "rgb8";  // rgb8 | mono8 (converted from what the file holds)
  bool loop = false;             // start again at the end (frame indices keep counting)
};

// nullptr and *error naming the option or the file on failure (missing file, unreadable first
// frame, no rate known, bad encoding).
std::unique_ptr<FrameSource> OpenFileSource(const FileSourceOptions& options, std::string* error);

}  // namespace magpie::camera
