// The camera driver without a camera: ROS camera_info YAML files (round trip, errors naming the
// key and line), the file source over an image sequence written here (order, pixels, end,
// loop, size changes), and the component on the lockstep executor publishing every frame with a
// CameraInfo of the same stamp.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "magpie/camera/camera_calibration.hpp"
#include "magpie/camera/camera_component.hpp"
#include "magpie/camera/frame_source.hpp"
#include "magpie/runtime/context.hpp"
#include "magpie/runtime/domain.hpp"
#include "magpie/runtime/executor.hpp"
#include "magpie/runtime/msg_convert.hpp"
#include "../../runtime/test_util.hpp"

namespace magpie::camera {
namespace {
namespace fs = std::filesystem;

using runtime::testing::TempDir;

CameraCalibration Calibration(uint32_t w = 64, uint32_t h = 48) {
  CameraCalibration c;
  c.camera_name = "nadir";
  c.width = w;
  c.height = h;
  c.d = {-0.1, 0.01, 0.001, -0.002, 0.0};
  c.k = {50.5, 0, 31.5, 0, 50.25, 23.75, 0, 0, 1};
  c.p = {50.5, 0, 31.5, 0, 0, 50.25, 23.75, 0, 0, 0, 1, 0};
  return c;
}

// frames/0000.png ...: frame i has blue = i, green = 10 + i, red = 20 + i everywhere (BGR files).
std::string WriteSequence(const TempDir& dir, int n, int w = 64, int h = 48) {
  fs::create_directories(dir.path() + "/frames");
  for (int i = 0; i < n; ++i) {
    char name[64];
    std::snprintf(name, sizeof(name), "/frames/%04d.png", i);
    cv::imwrite(dir.path() + name, cv::Mat(h, w, CV_8UC3, cv::Scalar(i, 10 + i, 20 + i)));
  }
  return dir.path() + "/frames/%04d.png";
}

TEST(CameraCalibration, RosCameraInfoYamlRoundTrips) {
  const CameraCalibration c = Calibration();
  CameraCalibration back;
  std::string error;
  ASSERT_TRUE(ParseCameraCalibration(CameraCalibrationYaml(c), "mem", &back, &error)) << error;
  EXPECT_EQ(back.camera_name, "nadir");
  EXPECT_EQ(back.width, 64u);
  EXPECT_EQ(back.height, 48u);
  EXPECT_EQ(back.distortion_model, "plumb_bob");
  EXPECT_EQ(back.d, c.d);
  EXPECT_EQ(back.k, c.k);
  EXPECT_EQ(back.r, c.r);
  EXPECT_EQ(back.p, c.p);
}

TEST(CameraCalibration, ReadsTheFileCameraCalibrationWrites) {
  // As ROS camera_calibration / camera_info_manager write it.
  const std::string text =
      "image_width: 640\nimage_height: 480\ncamera_name: narrow_stereo\n"
      "camera_matrix:\n  rows: 3\n  cols: 3\n  data: [430.2, 0, 306.6, 0, 430.5, 227.2, 0, 0, 1]\n"
      "distortion_model: plumb_bob\n"
      "distortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [-0.337, 0.118, 0.0005, -0.0004, 0]\n"
      "rectification_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n"
      "projection_matrix:\n  rows: 3\n  cols: 4\n  data: [356.4, 0, 304.6, 0, 0, 395.6, 226.5, 0, 0, 0, 1, 0]\n";
  CameraCalibration c;
  std::string error;
  ASSERT_TRUE(ParseCameraCalibration(text, "ost.yaml", &c, &error)) << error;
  EXPECT_DOUBLE_EQ(c.k[0], 430.2);
  EXPECT_DOUBLE_EQ(c.p[5], 395.6);
  EXPECT_DOUBLE_EQ(c.d[0], -0.337);
}

TEST(CameraCalibration, ErrorsNameTheFileLineAndKey) {
  const std::string good = CameraCalibrationYaml(Calibration());
  auto replace = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    s.replace(s.find(from), from.size(), to);
    return s;
  };
  const std::pair<std::string, std::string> cases[] = {
      {replace("image_width: 64", "image_width: -3"), "cam.yaml:1: image_width: expected an integer in [1, 65535] px, got -3"},
      {replace("image_width: 64\n", ""), "image_width: expected the image width in px, got nothing"},
      {replace("rows: 3\n  cols: 3\n  data: [50.5", "rows: 3\n  cols: 3\n  data: [-1"), "camera_matrix: expected fx > 0 and fy > 0"},
      {replace("data: [50.5, 0, 31.5, 0, 50.25, 23.75, 0, 0, 1]", "data: [50.5, 0, 31.5]"), "camera_matrix.data: expected 9 numbers, got 3"},
      {replace("distortion_model: plumb_bob", "distortion_model: fisheye9"), "distortion_model: expected plumb_bob, rational_polynomial or equidistant"},
      {replace("cols: 5\n  data: [-0.1, ", "cols: 4\n  data: ["), "distortion_coefficients: expected 5 coefficients for plumb_bob, got 4"},
      {replace("31.5, 0, 50.25", "310.5, 0, 50.25"), "camera_matrix: expected a principal point inside the image"},
      {replace("data: [1, 0, 0, 0, 1, 0, 0, 0, 1]", "data: [1, 0, 0, 0, x, 0, 0, 0, 1]"), "rectification_matrix.data[4]: expected a number, got 'x'"},
      {"image_width: [1\n", "cam.yaml:"},
  };
  for (const auto& [text, expected] : cases) {
    CameraCalibration c;
    std::string error;
    EXPECT_FALSE(ParseCameraCalibration(text, "cam.yaml", &c, &error)) << expected;
    EXPECT_NE(error.find(expected), std::string::npos) << error;
  }
  CameraCalibration c;
  std::string error;
  EXPECT_FALSE(LoadCameraCalibration("/nonexistent/cam.yaml", &c, &error));
  EXPECT_NE(error.find("/nonexistent/cam.yaml: cannot open"), std::string::npos) << error;
}

TEST(FileSource, ImageSequenceInOrderWithPixelsAndTimesThenTheEnd) {
  TempDir dir;
  FileSourceOptions o;
  o.path = WriteSequence(dir, 5);
  o.rate_hz = 20.0;
  std::string error;
  auto source = OpenFileSource(o, &error);
  ASSERT_NE(source, nullptr) << error;
  EXPECT_EQ(source->width(), 64);
  EXPECT_EQ(source->height(), 48);
  Frame f;
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(source->Next(&f, &error)) << i << ": " << error;
    EXPECT_EQ(f.index, static_cast<uint64_t>(i));
    EXPECT_EQ(f.source_time_ns, i * 50'000'000);
    EXPECT_EQ(f.encoding, "rgb8");
    ASSERT_EQ(f.image.type(), CV_8UC3);
    const cv::Vec3b px = f.image.at<cv::Vec3b>(10, 10);
    EXPECT_EQ(px[0], 20 + i);  // red first: the file's BGR converted to rgb8
    EXPECT_EQ(px[1], 10 + i);
    EXPECT_EQ(px[2], i);
  }
  EXPECT_FALSE(source->Next(&f, &error));
  EXPECT_EQ(error, "");  // the end, not a failure
}

TEST(FileSource, LoopsAndConvertsToMono) {
  TempDir dir;
  FileSourceOptions o;
  o.path = WriteSequence(dir, 3);
  o.rate_hz = 10.0;
  o.loop = true;
  o.encoding = "mono8";
  std::string error;
  auto source = OpenFileSource(o, &error);
  ASSERT_NE(source, nullptr) << error;
  Frame f;
  for (int i = 0; i < 7; ++i) ASSERT_TRUE(source->Next(&f, &error)) << error;
  EXPECT_EQ(f.index, 6u);  // indices keep counting across the loop
  ASSERT_EQ(f.image.type(), CV_8UC1);
  // Frame 6 is file frame 0 again: gray of BGR (0, 10, 20).
  EXPECT_NEAR(f.image.at<uint8_t>(5, 5), 0.114 * 0 + 0.587 * 10 + 0.299 * 20, 1.0);
}

TEST(FileSource, BadOptionsAndFilesAreClearErrors) {
  TempDir dir;
  std::string error;
  FileSourceOptions o;
  EXPECT_EQ(OpenFileSource(o, &error), nullptr);
  EXPECT_NE(error.find("path: empty"), std::string::npos) << error;
  o.path = WriteSequence(dir, 2);
  o.encoding = "bgr8";
  EXPECT_EQ(OpenFileSource(o, &error), nullptr);
  EXPECT_NE(error.find("encoding = 'bgr8', expected rgb8 or mono8"), std::string::npos) << error;
  o.encoding = "rgb8";
  o.rate_hz = 0.0;  // an image sequence has no rate of its own
  EXPECT_EQ(OpenFileSource(o, &error), nullptr);
  EXPECT_NE(error.find("expected rate_hz in (0, 1000] Hz"), std::string::npos) << error;
  o.path = dir.path() + "/missing/%04d.png";
  o.rate_hz = 10;
  EXPECT_EQ(OpenFileSource(o, &error), nullptr);
  EXPECT_NE(error.find("missing/%04d.png"), std::string::npos) << error;
}

TEST(FileSource, VideoFileAtItsOwnRate) {
  TempDir dir;
  const std::string path = dir.path() + "/clip.avi";
  {
    cv::VideoWriter w(path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25.0, cv::Size(64, 48));
    if (!w.isOpened()) GTEST_SKIP() << "this OpenCV cannot write MJPG AVI files";
    for (int i = 0; i < 10; ++i) w.write(cv::Mat(48, 64, CV_8UC3, cv::Scalar(10 * i, 100, 200)));
  }
  FileSourceOptions o;
  o.path = path;
  std::string error;
  auto source = OpenFileSource(o, &error);
  ASSERT_NE(source, nullptr) << error;
  EXPECT_DOUBLE_EQ(source->rate_hz(), 25.0);
  Frame f;
  int n = 0;
  while (source->Next(&f, &error)) ++n;
  EXPECT_EQ(error, "");
  EXPECT_EQ(n, 10);
  EXPECT_EQ(f.source_time_ns, 9 * 40'000'000);
}

// A probe on the same context records what the camera component publishes.
class Probe : public runtime::Component {
 public:
  std::vector<int64_t> image_stamps, info_stamps;
  std::vector<uint8_t> first_pixels;
  sensor_msgs::msg::CameraInfo info;

 protected:
  runtime::CallbackReturn OnConfigure() override {
    image_sub_ = CreateSubscription<sensor_msgs::msg::Image>(
        AgentTopic("camera/image_raw"), "sensor", [this](const sensor_msgs::msg::Image& m) {
          image_stamps.push_back(runtime::StampNs(m.header().stamp()));
          first_pixels.push_back(m.data()[0]);
          EXPECT_EQ(m.encoding(), "rgb8");
          EXPECT_EQ(m.step(), 64u * 3);
          EXPECT_EQ(m.header().frame_id(), "mav1/camera");
        });
    info_sub_ = CreateSubscription<sensor_msgs::msg::CameraInfo>(
        AgentTopic("camera/camera_info"), "latched", [this](const sensor_msgs::msg::CameraInfo& m) {
          info_stamps.push_back(runtime::StampNs(m.header().stamp()));
          info = m;
        });
    return runtime::CallbackReturn::kSuccess;
  }

 private:
  std::shared_ptr<runtime::Subscription<sensor_msgs::msg::Image>> image_sub_;
  std::shared_ptr<runtime::Subscription<sensor_msgs::msg::CameraInfo>> info_sub_;
};

runtime::GivenValue Given(const std::string& v) {
  runtime::GivenValue g;
  g.scalar = v;
  g.origin = "(test)";
  return g;
}

TEST(CameraComponent, PublishesEveryFrameWithACameraInfoOfTheSameStamp) {
  TempDir dir;
  const std::string pattern = WriteSequence(dir, 8);
  const std::string calib = dir.Write("cam.yaml", CameraCalibrationYaml(Calibration()));
  runtime::SimClock clock;
  runtime::Executor executor(clock);
  std::string error;
  auto context = runtime::Context::Create(
      {"mav1", runtime::ReserveLocalDomain(2), std::string(MAGPIE_SOURCE_DIR) + "/bringup/qos_profiles.xml"},
      executor, &error);
  ASSERT_NE(context, nullptr) << error;
  Probe probe;
  probe.Bind(*context, "probe");
  ASSERT_TRUE(probe.Configure(&error) && probe.Activate(&error)) << error;
  CameraComponent camera;
  runtime::GivenParameters p;
  p["source_path"] = Given(pattern);
  p["rate_hz"] = Given("20");
  p["camera_info_file"] = Given(calib);
  camera.Bind(*context, "camera", p);
  ASSERT_TRUE(camera.Configure(&error)) << error;
  ASSERT_TRUE(camera.Activate(&error)) << error;
  executor.SpinLockstep(clock, runtime::SToNs(1.0));  // 20 ticks, 8 frames
  ASSERT_EQ(probe.image_stamps.size(), 8u);
  EXPECT_EQ(probe.info_stamps, probe.image_stamps);  // one CameraInfo per image, the same stamp
  for (size_t i = 0; i < 8; ++i) {
    EXPECT_EQ(probe.image_stamps[i], static_cast<int64_t>(i + 1) * 50'000'000) << i;
    EXPECT_EQ(probe.first_pixels[i], 20 + i) << i;  // in order, none skipped
  }
  EXPECT_EQ(probe.info.width(), 64u);
  EXPECT_DOUBLE_EQ(probe.info.k()[0], 50.5);
  EXPECT_EQ(probe.info.d().size(), 5u);
  const CameraCounters c = camera.counters();
  EXPECT_EQ(c.published, 8u);
  EXPECT_EQ(c.late, 0u);
  EXPECT_TRUE(c.ended);
  camera.Deactivate(&error);
  probe.Deactivate(&error);
}

TEST(CameraComponent, MismatchedCalibrationOrMissingFilesAreErrorsNamingTheParameter) {
  TempDir dir;
  const std::string pattern = WriteSequence(dir, 2);
  runtime::SimClock clock;
  runtime::Executor executor(clock);
  std::string error;
  auto context = runtime::Context::Create(
      {"mav1", runtime::ReserveLocalDomain(2), std::string(MAGPIE_SOURCE_DIR) + "/bringup/qos_profiles.xml"},
      executor, &error);
  ASSERT_NE(context, nullptr) << error;
  const std::pair<std::string, std::string> cases[] = {
      {dir.Write("big.yaml", CameraCalibrationYaml(Calibration(640, 480))), "is for 640x480, the frames of"},
      {"", "camera_info_file: empty"},
      {dir.path() + "/none.yaml", "none.yaml: cannot open"},
  };
  for (const auto& [calib, expected] : cases) {
    CameraComponent camera;
    runtime::GivenParameters p;
    p["source_path"] = Given(pattern);
    p["rate_hz"] = Given("20");
    p["camera_info_file"] = Given(calib);
    camera.Bind(*context, "camera", p);
    EXPECT_FALSE(camera.Configure(&error)) << expected;
    EXPECT_NE(error.find(expected), std::string::npos) << error;
  }
}

}  // namespace
}  // namespace magpie::camera
