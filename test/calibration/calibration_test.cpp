// Camera-mount calibration (components/calibration): the mount convention is the simulator's and
// object_detection's; a mount is recovered from synthetic sightings with noise and outliers (and
// not without the solve: the negative control); matching to the survey; the pose track; the
// survey file's errors; a flight log written to MCAP and read back, with a distorted camera.
#include <fastdds/rtps/common/SerializedPayload.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <cstdio>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <random>
#include <sstream>
#include <sys/wait.h>
#include <yaml-cpp/yaml.h>

#include "magpie/calibration/camera_mount.hpp"
#include "magpie/calibration/flight_log.hpp"
#include "magpie/recording/mcap_writer.hpp"
#include "magpie/sim/scenario.hpp"
#include "magpie_msgs/msg/object_detections.hpp"
#include "nav_msgs/msg/odometry.hpp"
#include "sensor_msgs/msg/camera_info.hpp"

namespace magpie::calibration {
namespace {

constexpr double kDeg = M_PI / 180.0;

Pinhole Camera() { return {568.876, 568.876, 512.0, 384.0}; }

CameraMount Injected() {
  CameraMount m;
  m.p_BC_m = Eigen::Vector3d(0.128868, -0.028868, -0.071132);
  m.rpy_offset_rad = Eigen::Vector3d(0.030230, -0.030230, 0.030230);
  return m;
}

Eigen::Isometry3d Pose(double x, double y, double z, double roll, double pitch, double yaw) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

std::vector<SurveyedDisc> Survey() {
  return {{"red", {4, 3, 0.01}},   {"green", {10, 4, 0.01}}, {"blue", {17, 3, 0.01}},
          {"yellow", {21, 6, 0.01}}, {"green", {20, 12, 0.01}}, {"red", {14, 11, 0.01}}};
}

// Poses over the discs from 8 m down to 1.5 m, tilted up to 8 degrees, at several headings; each
// disc in view is seen at `truth` with `noise_px`, and every 10th sighting is an outlier.
std::vector<Sighting> Synthetic(const CameraMount& truth, double noise_px, int* outliers) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, noise_px);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const Eigen::Isometry3d T_BC = MountT_BC(truth);
  std::vector<Sighting> out;
  int n = 0;
  *outliers = 0;
  const auto survey = Survey();
  for (int k = 0; k < 400; ++k) {
    const SurveyedDisc& target = survey[static_cast<size_t>(k) % survey.size()];
    const double alt = 1.5 + 6.5 * u01(rng);
    const Eigen::Isometry3d T_WB =
        Pose(target.p_W_m.x() + (u01(rng) - 0.5) * 0.3 * alt, target.p_W_m.y() + (u01(rng) - 0.5) * 0.3 * alt, alt,
             (u01(rng) - 0.5) * 16 * kDeg, (u01(rng) - 0.5) * 16 * kDeg, (u01(rng) - 0.5) * 2 * M_PI);
    for (const auto& d : survey) {
      Eigen::Vector2d uv;
      if (!Reproject(Camera(), T_BC, T_WB, d.p_W_m, &uv)) continue;
      if (uv.x() < 0 || uv.y() < 0 || uv.x() > 1024 || uv.y() > 768) continue;
      Sighting s;
      s.stamp_ns = k * 100000000LL;
      s.T_WB = T_WB;
      s.p_W_m = d.p_W_m;
      s.uv_px = uv + Eigen::Vector2d(noise(rng), noise(rng));
      if (++n % 10 == 0) {
        s.uv_px += Eigen::Vector2d(30.0 + 50.0 * u01(rng), -40.0 * u01(rng));
        ++*outliers;
      }
      out.push_back(s);
    }
  }
  return out;
}

TEST(CameraMount, IsTheSimulatorsConventionAndItsRpyRoundTrips) {
  for (const Eigen::Vector3d& rpy : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.03, -0.03, 0.03),
                                    Eigen::Vector3d(0.2, 0.1, -1.0), Eigen::Vector3d(-0.4, 0.3, 2.5)}) {
    sim::CameraMountOptions sim_mount;
    sim_mount.p_BC_m = Eigen::Vector3d(0.1, 0.02, -0.1);
    sim_mount.rpy_offset_rad = rpy;
    CameraMount m{sim_mount.p_BC_m, rpy};
    EXPECT_TRUE(MountT_BC(m).matrix().isApprox(sim_mount.T_BC().matrix(), 1e-12)) << rpy.transpose();
    EXPECT_TRUE(RpyOffsetOf(MountT_BC(m).linear()).isApprox(rpy, 1e-9) || rpy.isZero()) << rpy.transpose();
    EXPECT_LT(RpyOffsetOf(MountT_BC(m).linear()).norm() - rpy.norm(), 1e-9);
  }
  // The injected error of the calibration flight: 3 degrees and 5 cm.
  EXPECT_NEAR(AngleBetween(MountT_BC(Injected()).linear(), MountT_BC(CameraMount()).linear()) / kDeg, 3.0, 0.02);
  EXPECT_NEAR((Injected().p_BC_m - CameraMount().p_BC_m).norm(), 0.05, 1e-4);
}

TEST(CameraMount, RecoversAnInjectedMountFromNoisySightingsWithOutliers) {
  int outliers = 0;
  const std::vector<Sighting> sightings = Synthetic(Injected(), 0.5, &outliers);
  ASSERT_GT(sightings.size(), 500u);
  ASSERT_GT(outliers, 50);
  MountSolveResult r;
  std::string error;
  ASSERT_TRUE(SolveCameraMount(sightings, Camera(), CameraMount(), MountSolveOptions(), &r, &error)) << error;
  const double rotation_deg = AngleBetween(MountT_BC(r.mount).linear(), MountT_BC(Injected()).linear()) / kDeg;
  const double position_m = (r.mount.p_BC_m - Injected().p_BC_m).norm();
  EXPECT_LT(rotation_deg, 0.05);
  EXPECT_LT(position_m, 0.003);
  std::printf("recovered to %.4f deg and %.2f mm\n", rotation_deg, position_m * 1000.0);
  EXPECT_GT(r.rms_before_px, 20.0) << "the nominal mount is 3 degrees off";
  EXPECT_LT(r.rms_after_px, 1.0);
  EXPECT_NEAR(r.inliers, static_cast<int>(sightings.size()) - outliers, outliers / 5);
  for (int i = 0; i < 3; ++i) {
    EXPECT_GT(r.rotation_sigma_rad[i], 0.0);
    EXPECT_LT(r.rotation_sigma_rad[i], 0.05 * kDeg);
    EXPECT_GT(r.translation_sigma_m[i], 0.0);
    EXPECT_LT(r.translation_sigma_m[i], 0.005);
  }
  // Without the robust loss the outliers pull the solution away (the negative control).
  MountSolveOptions plain;
  plain.huber_px = 1e6;
  MountSolveResult p;
  ASSERT_TRUE(SolveCameraMount(sightings, Camera(), CameraMount(), plain, &p, &error)) << error;
  const double plain_rotation_deg = AngleBetween(MountT_BC(p.mount).linear(), MountT_BC(Injected()).linear()) / kDeg;
  const double plain_position_m = (p.mount.p_BC_m - Injected().p_BC_m).norm();
  std::printf("without the robust loss: %.4f deg and %.2f mm\n", plain_rotation_deg, plain_position_m * 1000.0);
  EXPECT_GT(plain_rotation_deg + plain_position_m / 0.01, 2.0 * (rotation_deg + position_m / 0.01));
  // Rotation only: the position stays where it started.
  MountSolveOptions rotation_only;
  rotation_only.estimate_translation = false;
  ASSERT_TRUE(SolveCameraMount(sightings, Camera(), CameraMount(), rotation_only, &p, &error)) << error;
  EXPECT_EQ(p.mount.p_BC_m, CameraMount().p_BC_m);
  EXPECT_LT(AngleBetween(MountT_BC(p.mount).linear(), MountT_BC(Injected()).linear()) / kDeg, 0.5);
}

TEST(CameraMount, RefusesTooFewSightingsAndPointsBehindTheCamera) {
  int outliers = 0;
  std::vector<Sighting> s = Synthetic(Injected(), 0.5, &outliers);
  MountSolveResult r;
  std::string error;
  std::vector<Sighting> few(s.begin(), s.begin() + 9);
  EXPECT_FALSE(SolveCameraMount(few, Camera(), CameraMount(), MountSolveOptions(), &r, &error));
  EXPECT_EQ(error, "only 9 sightings of surveyed discs (at least 10 needed)");
  s[3].p_W_m.z() = 50.0;  // above the MAV: behind a downward camera
  EXPECT_FALSE(SolveCameraMount(s, Camera(), CameraMount(), MountSolveOptions(), &r, &error));
  EXPECT_NE(error.find("is behind the camera at the initial mount"), std::string::npos) << error;
  EXPECT_FALSE(SolveCameraMount(s, Pinhole{}, CameraMount(), MountSolveOptions(), &r, &error));
  EXPECT_EQ(error, "the camera's fx and fy must be > 0");
}

TEST(Associate, MatchesByColourWithinTheGateAndRefusesAmbiguity) {
  const auto survey = Survey();
  const Eigen::Isometry3d T_WB = Pose(12, 7, 9, 0, 0, 0);
  const Eigen::Isometry3d T_BC = MountT_BC(CameraMount());
  Eigen::Vector2d red, green;
  ASSERT_TRUE(Reproject(Camera(), T_BC, T_WB, survey[5].p_W_m, &red));     // red at (14, 11)
  ASSERT_TRUE(Reproject(Camera(), T_BC, T_WB, survey[1].p_W_m, &green));  // green at (10, 4)
  std::vector<Detection> d = {{1, "red", red + Eigen::Vector2d(10, 5)},
                              {1, "green", green},
                              {1, "blue", red},                            // no blue there
                              {1, "red", red + Eigen::Vector2d(200, 0)}};  // outside the gate
  std::vector<Eigen::Isometry3d> poses(d.size(), T_WB);
  int unmatched = 0;
  const auto s = Associate(d, poses, survey, Camera(), CameraMount(), AssociationOptions(), &unmatched);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].disc, 5);
  EXPECT_EQ(s[1].disc, 1);
  EXPECT_EQ(unmatched, 2);
  // Two surveyed reds equally near: ambiguous, not matched.
  std::vector<SurveyedDisc> twins = {{"red", {0, 1, 0}}, {"red", {0, -1, 0}}};
  Eigen::Vector2d mid;
  ASSERT_TRUE(Reproject(Camera(), T_BC, Pose(0, 0, 30, 0, 0, 0), Eigen::Vector3d(0, 0, 0), &mid));
  const auto a = Associate({{1, "red", mid}}, {Pose(0, 0, 30, 0, 0, 0)}, twins, Camera(), CameraMount(),
                           AssociationOptions(), &unmatched);
  EXPECT_TRUE(a.empty());
  EXPECT_EQ(unmatched, 1);
}

TEST(PoseTrack, InterpolatesWithinGapsAndRefusesOutsideAndAcrossGaps) {
  PoseTrack t;
  t.Add(0, Pose(0, 0, 1, 0, 0, 0));
  t.Add(10'000'000, Pose(1, 0, 1, 0, 0, 0.2));
  t.Add(200'000'000, Pose(2, 0, 1, 0, 0, 0.2));
  t.Add(5'000'000, Pose(9, 9, 9, 0, 0, 0));  // older than the last: dropped
  EXPECT_EQ(t.size(), 3u);
  EXPECT_EQ(t.out_of_order(), 1u);
  Eigen::Isometry3d T;
  ASSERT_TRUE(t.At(5'000'000, 50'000'000, &T));
  EXPECT_NEAR(T.translation().x(), 0.5, 1e-12);
  EXPECT_NEAR(Eigen::AngleAxisd(T.linear()).angle(), 0.1, 1e-9);
  ASSERT_TRUE(t.At(10'000'000, 50'000'000, &T));
  EXPECT_NEAR(T.translation().x(), 1.0, 1e-12);
  EXPECT_FALSE(t.At(100'000'000, 50'000'000, &T)) << "across a 190 ms gap";
  EXPECT_FALSE(t.At(-1, 50'000'000, &T));
  EXPECT_FALSE(t.At(200'000'001, 50'000'000, &T));
}

class TempDir : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::path(MAGPIE_BINARY_DIR) / ("tmp_calibration_" + std::to_string(::getpid()) + "_" +
                                                       ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string Write(const std::string& name, const std::string& text) {
    const std::string p = (dir_ / name).string();
    std::ofstream(p) << text;
    return p;
  }
  std::filesystem::path dir_;
};

using Survey_ = TempDir;
TEST_F(Survey_, RoundTripsAndNamesFileLineAndKeyOfEachError) {
  std::vector<SurveyedDisc> read;
  std::string error;
  ASSERT_TRUE(ReadSurvey(Write("ok.yaml", SurveyYaml(Survey())), &read, &error)) << error;
  ASSERT_EQ(read.size(), Survey().size());
  for (size_t i = 0; i < read.size(); ++i) {
    EXPECT_EQ(read[i].color, Survey()[i].color);
    EXPECT_EQ(read[i].p_W_m, Survey()[i].p_W_m);
  }
  struct Case {
    std::string text, expected;
  };
  const std::vector<Case> cases = {
      {"discs: []\n", "s.yaml:1: discs: expected a non-empty list"},
      {"disc:\n  - {color: red, position_m: [1, 2, 0]}\n", "s.yaml:1: discs: expected a list"},
      {"discs:\n  - {color: red, position_m: [1, 2]}\n", "s.yaml:2: discs[0].position_m: expected [x, y, z]"},
      {"discs:\n  - {color: red, position_m: [1, .nan, 0]}\n", "s.yaml:2: discs[0].position_m[1]: expected a finite number"},
      {"discs:\n  - {color: red, position_m: [1, x, 0]}\n", "s.yaml:2: discs[0].position_m[1]: expected a finite number"},
      {"discs:\n  - {position_m: [1, 2, 0]}\n", "s.yaml:2: discs[0].color: expected a colour name"},
      {"discs:\n  - {color: red, position_m: [1, 2, 0], size: 3}\n", "s.yaml:2: discs[0].size: expected only color and position_m"},
      {"discs:\n  - {color: red, position_m: [1, 2, 0]}\n  - {color: blue, position_m: [1, 2, 0]}\n",
       "s.yaml:3: discs[1].position_m: expected a position not given before (discs[0] is there)"},
      {"discs:\n  - {color: red, position_m: [1, 2, 0]}\nextra: 1\n", "s.yaml:3: extra: expected no other key than discs"},
  };
  for (const auto& c : cases) {
    const std::string path = Write("s.yaml", c.text);
    EXPECT_FALSE(ReadSurvey(path, &read, &error)) << c.text;
    EXPECT_NE(error.find(c.expected), std::string::npos) << error << "\nexpected: " << c.expected;
    EXPECT_EQ(error.rfind(path, 0), 0u) << error;
  }
  EXPECT_FALSE(ReadSurvey((dir_ / "missing.yaml").string(), &read, &error));
  EXPECT_NE(error.find("missing.yaml: cannot be read"), std::string::npos) << error;
}

template <class PubSub, class Msg>
std::vector<uint8_t> Cdr(Msg& msg) {
  PubSub type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&msg)());
  EXPECT_TRUE(type.serialize(&msg, &payload));
  return std::vector<uint8_t>(payload.data, payload.data + payload.length);
}

void Stamp(builtin_interfaces::msg::Time* t, int64_t ns) {
  t->sec(static_cast<int32_t>(ns / 1000000000LL));
  t->nanosec(static_cast<uint32_t>(ns % 1000000000LL));
}

class FlightLogFile : public TempDir {
 protected:
  static constexpr double kDist[5] = {-0.05, 0.01, 0.0005, -0.0003, 0.0};
  // Writes the synthetic flight; returns its sightings (the truth of each detection).
  std::vector<Sighting> WriteFlight(const std::string& path, int* outliers) {
    const std::vector<double> dist(kDist, kDist + 5);
    cv::Mat K = (cv::Mat_<double>(3, 3) << Camera().fx, 0, Camera().cx, 0, Camera().fy, Camera().cy, 0, 0, 1);
    recording::McapWriter w;
    std::string error;
    EXPECT_TRUE(w.Open(path, recording::McapWriterOptions(), &error)) << error;
    // Channels named as magpie's recorder names them (ROS 2 names).
    const uint16_t odom = w.AddChannel("/mav1/odometry", "cdr", 0, {}, &error);
    const uint16_t dets = w.AddChannel("/mav1/object_detections", "cdr", 0, {}, &error);
    const uint16_t info = w.AddChannel("/mav1/camera/camera_info", "cdr", 0, {}, &error);
    EXPECT_TRUE(odom && dets && info) << error;
    sensor_msgs::msg::CameraInfo ci;
    ci.width(1024);
    ci.height(768);
    ci.distortion_model("plumb_bob");
    ci.d(dist);
    ci.k({Camera().fx, 0, Camera().cx, 0, Camera().fy, Camera().cy, 0, 0, 1});
    auto bytes = Cdr<sensor_msgs::msg::CameraInfoPubSubType>(ci);
    EXPECT_TRUE(w.Write(info, 0, 0, 0, bytes.data(), bytes.size(), &error)) << error;
    const std::vector<Sighting> truth = Synthetic(Injected(), 0.3, outliers);
    uint32_t seq = 0;
    for (size_t i = 0; i < truth.size(); ++i) {
      const Sighting& s = truth[i];
      if (i == 0 || truth[i - 1].stamp_ns != s.stamp_ns) {
        // Two odometry samples 5 ms either side of the exposure: the pose comes from interpolation.
        for (int64_t dt : {-5'000'000LL, 5'000'000LL}) {
          nav_msgs::msg::Odometry o;
          Stamp(&o.header().stamp(), s.stamp_ns + 10'000'000 + dt);
          o.pose().pose().position().x(s.T_WB.translation().x());
          o.pose().pose().position().y(s.T_WB.translation().y());
          o.pose().pose().position().z(s.T_WB.translation().z());
          const Eigen::Quaterniond q(s.T_WB.linear());
          o.pose().pose().orientation().w(q.w());
          o.pose().pose().orientation().x(q.x());
          o.pose().pose().orientation().y(q.y());
          o.pose().pose().orientation().z(q.z());
          bytes = Cdr<nav_msgs::msg::OdometryPubSubType>(o);
          EXPECT_TRUE(w.Write(odom, ++seq, 0, 0, bytes.data(), bytes.size(), &error)) << error;
        }
      }
      // The detector's pixel: distorted.
      std::vector<cv::Point3d> ray = {
          {(s.uv_px.x() - Camera().cx) / Camera().fx, (s.uv_px.y() - Camera().cy) / Camera().fy, 1.0}};
      std::vector<cv::Point2d> px;
      cv::projectPoints(ray, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, cv::Mat(dist, true), px);
      magpie_msgs::msg::ObjectDetections d;
      Stamp(&d.header().stamp(), s.stamp_ns + 10'000'000);
      d.camera_altitude(s.T_WB.translation().z());
      magpie_msgs::msg::ObjectDetection x;
      for (const auto& disc : Survey()) {
        if (disc.p_W_m == s.p_W_m) x.color(disc.color);
      }
      x.u(px[0].x);
      x.v(px[0].y);
      d.detections().push_back(x);
      bytes = Cdr<magpie_msgs::msg::ObjectDetectionsPubSubType>(d);
      EXPECT_TRUE(w.Write(dets, ++seq, 0, 0, bytes.data(), bytes.size(), &error)) << error;
    }
    EXPECT_TRUE(w.Close(&error)) << error;
    return truth;
  }
};

// A flight written as the recorder would (CDR on ros2 channels), with a plumb_bob camera: the
// detector's distorted pixels are undistorted, the poses interpolated, the mount recovered.
TEST_F(FlightLogFile, AWrittenFlightIsReadBackAndCalibrated) {
  const std::string path = (dir_ / "flight.mcap").string();
  int outliers = 0;
  const std::vector<Sighting> truth = WriteFlight(path, &outliers);
  std::string error;
  FlightLog log;
  ASSERT_TRUE(ReadFlightLog(path, "mav1", "", &log, &error)) << error;
  EXPECT_EQ(log.detections.size(), truth.size());
  EXPECT_EQ(log.distortion_model, "plumb_bob");
  EXPECT_EQ(log.undecodable, 0u);
  for (size_t i = 0; i < truth.size(); i += 37) {
    EXPECT_LT((log.detections[i].uv_px - truth[i].uv_px).norm(), 0.01) << "undistorted back, " << i;
  }
  CalibrationOptions options;
  options.min_altitude_m = 0.0;
  CalibrationResult r;
  ASSERT_TRUE(CalibrateCameraMount(log, Survey(), options, &r, &error)) << error;
  EXPECT_LT(AngleBetween(MountT_BC(r.solve.mount).linear(), MountT_BC(Injected()).linear()) / kDeg, 0.02);
  EXPECT_LT((r.solve.mount.p_BC_m - Injected().p_BC_m).norm(), 0.002);
  EXPECT_GT(r.solve.sightings, static_cast<int>(truth.size()) - 2 * outliers) << "outliers beyond the second gate";
  // Missing topics are named.
  EXPECT_FALSE(ReadFlightLog(path, "mav2", "", &log, &error));
  EXPECT_EQ(error, path + ": no rt/mav2/camera/camera_info (the camera's calibration; record it with the flight)");
  EXPECT_FALSE(ReadFlightLog(path, "mav1", "rt/truth/mav1/odometry", &log, &error));
  EXPECT_EQ(error, path + ": no rt/truth/mav1/odometry (the state estimate)");
}

// magpie_calibrate on that file: the parameters it writes, its exit status and messages.
TEST_F(FlightLogFile, MagpieCalibrateWritesTheMountAndNamesBadInput) {
  const std::string path = (dir_ / "flight.mcap").string();
  int outliers = 0;
  WriteFlight(path, &outliers);
  const std::string survey = Write("survey.yaml", SurveyYaml(Survey()));
  const std::string tool = std::string(MAGPIE_BINARY_DIR) + "/bin/magpie_calibrate";
  auto run = [&](const std::string& args, std::string* out) {
    const std::string log = (dir_ / "out.txt").string();
    const int rc = std::system((tool + " " + args + " > " + log + " 2>&1").c_str());
    std::ifstream in(log);
    std::stringstream text;
    text << in.rdbuf();
    *out = text.str();
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  };
  std::string out;
  const std::string mount = (dir_ / "mount.yaml").string();
  ASSERT_EQ(run(path + " --survey " + survey + " --min-altitude-m 0 -o " + mount, &out), 0) << out;
  EXPECT_NE(out.find("reprojection RMS"), std::string::npos) << out;
  // The fragment parses and holds the recovered mount.
  YAML::Node y = YAML::LoadFile(mount);
  const YAML::Node p = y["components"]["object_detection"]["parameters"];
  ASSERT_TRUE(p["camera_position_B_m"] && p["camera_rpy_offset_rad"]) << out;
  CameraMount m;
  for (int i = 0; i < 3; ++i) {
    m.p_BC_m[i] = p["camera_position_B_m"][i].as<double>();
    m.rpy_offset_rad[i] = p["camera_rpy_offset_rad"][i].as<double>();
  }
  EXPECT_LT(AngleBetween(MountT_BC(m).linear(), MountT_BC(Injected()).linear()) / kDeg, 0.02);
  EXPECT_LT((m.p_BC_m - Injected().p_BC_m).norm(), 0.002);
  // Bad input: usage errors exit 2 naming the option, unusable files exit 1 naming the file.
  EXPECT_EQ(run(path, &out), 2);
  EXPECT_NE(out.find("--survey is required"), std::string::npos) << out;
  EXPECT_EQ(run(path + " --survey " + survey + " --min-altitude-m -3", &out), 2);
  EXPECT_NE(out.find("--min-altitude-m expects a number in [0, 1000] m"), std::string::npos) << out;
  EXPECT_EQ(run(path + " --survey " + survey + " --camera-rpy 0,0", &out), 2);
  EXPECT_NE(out.find("--camera-rpy expects R,P,Y"), std::string::npos) << out;
  EXPECT_EQ(run(path + " --survey " + survey + " --bogus 1", &out), 2);
  EXPECT_NE(out.find("unknown option --bogus"), std::string::npos) << out;
  EXPECT_EQ(run(path + " --survey " + (dir_ / "none.yaml").string(), &out), 1);
  EXPECT_NE(out.find("none.yaml: cannot be read"), std::string::npos) << out;
  EXPECT_EQ(run(path + " --survey " + survey + " --agent mav2", &out), 1);
  EXPECT_NE(out.find("no rt/mav2/camera/camera_info"), std::string::npos) << out;
  EXPECT_EQ(run(path + " --survey " + survey + " -o " + (dir_ / "no/such/dir.yaml").string(), &out), 1);
  EXPECT_NE(out.find("dir.yaml: cannot be written"), std::string::npos) << out;
  // Too high a floor leaves nothing to solve from: the reason, not a crash.
  EXPECT_EQ(run(path + " --survey " + survey + " --min-altitude-m 100", &out), 1);
  EXPECT_NE(out.find("only 0 sightings of surveyed discs"), std::string::npos) << out;
}

}  // namespace
}  // namespace magpie::calibration
