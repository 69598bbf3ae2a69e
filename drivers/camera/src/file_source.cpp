#include <cmath>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "magpie/camera/frame_source.hpp"

namespace magpie::camera {
namespace {

class FileSource final : public FrameSource {
 public:
  FileSource(const FileSourceOptions& o, double rate) : options_(o), rate_(rate) {}

  bool Open(std::string* error) {
    if (!capture_.open(options_.path)) {
      *error = options_.path + ": cannot open as a video or an image sequence";
      return false;
    }
    if (!Read(&first_, error)) {
      if (error->empty()) *error = options_.path + ": no frame in it";
      return false;
    }
    width_ = first_.cols;
    height_ = first_.rows;
    have_first_ = true;
    return true;
  }

  bool Next(Frame* frame, std::string* error) override {
    error->clear();
    cv::Mat raw;
    if (have_first_) {
      raw = first_;
      have_first_ = false;
    } else if (!Read(&raw, error)) {
      if (!error->empty() || !options_.loop) return false;
      capture_.release();
      if (!capture_.open(options_.path) || !Read(&raw, error)) {
        if (error->empty()) *error = options_.path + ": cannot read it again to loop";
        return false;
      }
    }
    if (raw.cols != width_ || raw.rows != height_) {
      *error = options_.path + ": frame " + std::to_string(index_) + " is " +
               std::to_string(raw.cols) + "x" + std::to_string(raw.rows) + ", expected " +
               std::to_string(width_) + "x" + std::to_string(height_) + " as the first";
      return false;
    }
    if (options_.encoding == "mono8") {
      if (raw.channels() == 1) {
        frame->image = raw.clone();
      } else {
        cv::cvtColor(raw, frame->image, raw.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
      }
    } else if (raw.channels() == 1) {
      cv::cvtColor(raw, frame->image, cv::COLOR_GRAY2RGB);
    } else {
      cv::cvtColor(raw, frame->image, raw.channels() == 4 ? cv::COLOR_BGRA2RGB : cv::COLOR_BGR2RGB);
    }
    frame->encoding = options_.encoding;
    frame->index = index_;
    frame->source_time_ns = static_cast<int64_t>(std::llround(static_cast<double>(index_) * 1e9 / rate_));
    ++index_;
    return true;
  }

  double rate_hz() const override { return rate_; }
  int width() const override { return width_; }
  int height() const override { return height_; }

 private:
  bool Read(cv::Mat* out, std::string* error) {
    cv::Mat m;
    if (!capture_.read(m) || m.empty()) return false;
    if (m.depth() != CV_8U) {
      *error = options_.path + ": frame " + std::to_string(index_) + " is not 8-bit";
      return false;
    }
    *out = m;
    return true;
  }

  FileSourceOptions options_;
  double rate_;
  cv::VideoCapture capture_;
  cv::Mat first_;
  bool have_first_ = false;
  int width_ = 0, height_ = 0;
  uint64_t index_ = 0;
};

}  // namespace

std::unique_ptr<FrameSource> OpenFileSource(const FileSourceOptions& options, std::string* error) {
  if (options.path.empty()) {
    *error = "path: empty, expected a video file or an image-sequence pattern (frames/%04d.png)";
    return nullptr;
  }
  if (options.encoding != "rgb8" && options.encoding != "mono8") {
    *error = "encoding = '" + options.encoding + "', expected rgb8 or mono8";
    return nullptr;
  }
  if (!(options.rate_hz >= 0.0 && options.rate_hz <= 1000.0)) {
    *error = "rate_hz = " + std::to_string(options.rate_hz) + ", expected (0, 1000] Hz or 0 (the file's own)";
    return nullptr;
  }
  double rate = options.rate_hz;
  if (rate == 0.0 && options.path.find('%') != std::string::npos) {
    // OpenCV reports a nominal rate for image sequences too (the demuxer's default): not theirs.
    *error = options.path + ": rate_hz = 0 but an image sequence has no frame rate of its own, "
             "expected rate_hz in (0, 1000] Hz";
    return nullptr;
  }
  if (rate == 0.0) {
    cv::VideoCapture probe(options.path);
    const double fps = probe.isOpened() ? probe.get(cv::CAP_PROP_FPS) : 0.0;
    if (!(fps > 0.0 && fps <= 1000.0)) {
      *error = options.path + ": rate_hz = 0 but the file has no frame rate (an image sequence?), "
               "expected rate_hz in (0, 1000] Hz";
      return nullptr;
    }
    rate = fps;
  }
  auto source = std::make_unique<FileSource>(options, rate);
  if (!source->Open(error)) return nullptr;
  return source;
}

}  // namespace magpie::camera
