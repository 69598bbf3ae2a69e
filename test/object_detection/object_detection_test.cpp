// object_detection end to end in one process: a probe component publishes CameraInfo, Odometry
// and rendered Images (sim/render) on a Context; the component runs on the lockstep executor.
#include "magpie/runtime/domain.hpp"
#include "magpie/object_detection/object_detection_component.hpp"

#include <unistd.h>

#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "magpie/object_detection/camera_mount.hpp"
#include "magpie/object_detection/pose_buffer.hpp"
#include "magpie/runtime/context.hpp"
#include "magpie/runtime/executor.hpp"
#include "magpie/sim/renderer.hpp"
#include "magpie/sim/scenario.hpp"

namespace magpie::perception {
namespace {

using runtime::CallbackReturn;
using runtime::SToNs;

// A DDS domain no other concurrently running test process holds (magpie/runtime/domain.hpp).
int UniqueDomain(int offset = 0) { return runtime::ReserveLocalDomain(offset); }
std::string QosFile() { return std::string(MAGPIE_SOURCE_DIR) + "/bringup/qos_profiles.xml"; }
std::string ColorsFile() { return std::string(MAGPIE_SOURCE_DIR) + "/bringup/config/colors.yaml"; }

runtime::GivenValue Scalar(const std::string& v) {
  runtime::GivenValue g;
  g.scalar = v;
  g.origin = "test: " + v;
  return g;
}
runtime::GivenValue Sequence(const std::vector<std::string>& v) {
  runtime::GivenValue g;
  g.is_sequence = true;
  g.sequence = v;
  g.origin = "test";
  return g;
}

void SetStamp(builtin_interfaces::msg::Time& t, int64_t ns) {
  t.sec(static_cast<int32_t>(ns / runtime::kNsPerS));
  t.nanosec(static_cast<uint32_t>(ns % runtime::kNsPerS));
}

Eigen::Isometry3d BodyPose(const Eigen::Vector3d& p, double roll, double pitch, double yaw) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  t.translation() = p;
  return t;
}

sensor_msgs::msg::CameraInfo CameraInfoOf(const sim::CameraModel& c) {
  sensor_msgs::msg::CameraInfo info;
  info.width(static_cast<uint32_t>(c.width));
  info.height(static_cast<uint32_t>(c.height));
  info.distortion_model("plumb_bob");
  info.d().assign(c.d.begin(), c.d.end());
  info.k() = {c.fx, 0.0, c.cx, 0.0, c.fy, c.cy, 0.0, 0.0, 1.0};
  info.r() = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0};
  info.p() = {c.fx, 0.0, c.cx, 0.0, 0.0, c.fy, c.cy, 0.0, 0.0, 0.0, 1.0, 0.0};
  return info;
}

nav_msgs::msg::Odometry OdometryOf(int64_t stamp_ns, const Eigen::Isometry3d& T_WB) {
  nav_msgs::msg::Odometry m;
  SetStamp(m.header().stamp(), stamp_ns);
  m.header().frame_id("world");
  m.child_frame_id("mav1/base_link");
  const Eigen::Quaterniond q(T_WB.linear());
  m.pose().pose().position().x(T_WB.translation().x());
  m.pose().pose().position().y(T_WB.translation().y());
  m.pose().pose().position().z(T_WB.translation().z());
  m.pose().pose().orientation().w(q.w());
  m.pose().pose().orientation().x(q.x());
  m.pose().pose().orientation().y(q.y());
  m.pose().pose().orientation().z(q.z());
  return m;
}

// Plays camera driver and state estimation: publishes on the detection component's inputs and
// records its output. `tick` (optional) runs every 10 ms of simulated time.
class Probe : public runtime::Component {
public:
  std::function<void(Probe&)> tick;
  std::vector<magpie_msgs::msg::ObjectDetections> received;
  std::shared_ptr<runtime::Publisher<sensor_msgs::msg::Image>> image;
  std::shared_ptr<runtime::Publisher<sensor_msgs::msg::CameraInfo>> info;
  std::shared_ptr<runtime::Publisher<nav_msgs::msg::Odometry>> odometry;
  int64_t now_ns() const { return NowNs(); }

protected:
  CallbackReturn OnConfigure() override {
    image = CreatePublisher<sensor_msgs::msg::Image>(AgentTopic("camera/image_raw"), "sensor");
    info =
        CreatePublisher<sensor_msgs::msg::CameraInfo>(AgentTopic("camera/camera_info"), "latched");
    odometry = CreatePublisher<nav_msgs::msg::Odometry>(AgentTopic("odometry"), "sensor");
    sub_ = CreateSubscription<magpie_msgs::msg::ObjectDetections>(
        AgentTopic("object_detections"), "sensor",
        [this](const magpie_msgs::msg::ObjectDetections& m) { received.push_back(m); });
    if (tick) timer_ = CreateTimer(0.01, [this] { tick(*this); });
    return CallbackReturn::kSuccess;
  }

private:
  std::shared_ptr<runtime::Subscription<magpie_msgs::msg::ObjectDetections>> sub_;
  std::shared_ptr<runtime::Timer> timer_;
};

class ObjectDetectionTest : public ::testing::Test {
protected:
  void SetUp() override {
    std::string error;
    context_ = runtime::Context::Create({"mav1", UniqueDomain(), QosFile()}, executor_, &error);
    ASSERT_TRUE(context_) << error;
  }
  void TearDown() override {
    probe_.Shutdown();
    detection_.Shutdown();
  }
  // Activates the detection component first (so it hears the probe's first samples).
  void Start(runtime::GivenParameters parameters) {
    std::string error;
    parameters["colors_file"] = Scalar(ColorsFile());
    detection_.Bind(*context_, "object_detection", parameters);
    ASSERT_TRUE(detection_.Configure(&error)) << error;
    ASSERT_TRUE(detection_.Activate(&error)) << error;
    probe_.Bind(*context_, "probe");
    ASSERT_TRUE(probe_.Configure(&error)) << error;
    ASSERT_TRUE(probe_.Activate(&error)) << error;
  }

  runtime::SimClock clock_;
  runtime::Executor executor_{clock_};
  std::unique_ptr<runtime::Context> context_;
  ObjectDetectionComponent detection_;
  Probe probe_;
};

TEST_F(ObjectDetectionTest, RenderedDiscIsDetectedWithinTwoCentimetresInWorld) {
  // A tilted camera mount (the convention of sim/world's CameraMountOptions) on a MAV flying at
  // 1 m/s, 5 m above the ground, slightly rolled, pitched and yawed.
  const Eigen::Vector3d p_BC(0.08, 0.02, -0.12);
  const Eigen::Vector3d rpy_offset(0.03, -0.02, 0.1);
  sim::CameraMountOptions mount;
  mount.p_BC_m = p_BC;
  mount.rpy_offset_rad = rpy_offset;
  const Eigen::Isometry3d T_BC = mount.T_BC();
  const Eigen::Vector3d disc_W(4.3, -1.7, 0.0);
  const Eigen::Vector3d v_WB(1.0, 0.0, 0.0);
  auto body_at = [&](int64_t t_ns) {
    return BodyPose(Eigen::Vector3d(3.8, -1.5, 5.0) + v_WB * runtime::NsToS(t_ns), 0.04, -0.03,
                    0.35);
  };
  const sim::CameraModel camera = sim::CameraModel::Default(1024, 768);
  sim::Renderer renderer(camera, sim::RenderOptions());
  sim::Scene scene;
  sim::Disc disc;
  disc.center_W = disc_W;
  disc.color = "red";
  scene.discs.push_back(disc);

  std::vector<Eigen::Vector3d> truth_C;
  int ticks = 0;
  probe_.tick = [&](Probe& p) {
    const int64_t now = p.now_ns();
    if (ticks++ == 0) p.info->Publish(CameraInfoOf(camera));
    // Odometry 7 ms late (stamps 3, 13, 23, ... ms); images stamped 12 ms ago, between two
    // odometry samples, published every 100 ms: the component interpolates the pose.
    p.odometry->Publish(OdometryOf(now - SToNs(0.007), body_at(now - SToNs(0.007))));
    if (ticks % 10 == 5) {
      const int64_t stamp = now - SToNs(0.012);
      const Eigen::Isometry3d T_WC = body_at(stamp) * T_BC;
      truth_C.push_back(T_WC.inverse() * disc_W);
      sensor_msgs::msg::Image img;
      SetStamp(img.header().stamp(), stamp);
      img.header().frame_id("mav1/camera");
      img.width(static_cast<uint32_t>(camera.width));
      img.height(static_cast<uint32_t>(camera.height));
      img.encoding("rgb8");
      img.step(static_cast<uint32_t>(3 * camera.width));
      img.data().resize(static_cast<size_t>(3 * camera.width * camera.height));
      cv::Mat view(camera.height, camera.width, CV_8UC3, img.data().data());
      ASSERT_TRUE(renderer.Render(T_WC, scene, static_cast<uint64_t>(ticks), &view));
      p.image->Publish(img);
    }
  };
  runtime::GivenParameters params;
  params["camera_position_B_m"] = Sequence({"0.08", "0.02", "-0.12"});
  params["camera_rpy_offset_rad"] = Sequence({"0.03", "-0.02", "0.1"});
  Start(params);
  // The component's extrinsics are exactly the simulator's.
  EXPECT_TRUE(detection_.T_BC().isApprox(T_BC, 1e-15));
  executor_.SpinLockstep(clock_, SToNs(1.0));

  ASSERT_NE(detection_.detector(), nullptr);
  EXPECT_EQ(detection_.counters().detector_builds, 1u);
  EXPECT_EQ(detection_.counters().images, 10u);
  EXPECT_EQ(detection_.counters().skipped_no_pose, 0u);
  ASSERT_EQ(probe_.received.size(), 10u);
  ASSERT_EQ(truth_C.size(), 10u);
  for (size_t i = 0; i < probe_.received.size(); ++i) {
    const auto& m = probe_.received[i];
    EXPECT_EQ(m.header().frame_id(), "mav1/camera");
    ASSERT_EQ(m.detections().size(), 1u) << "frame " << i;
    const auto& d = m.detections()[0];
    const Eigen::Vector3d p_W(d.position_world().x(), d.position_world().y(),
                              d.position_world().z());
    const Eigen::Vector3d p_C(d.position_camera().x(), d.position_camera().y(),
                              d.position_camera().z());
    EXPECT_LT((p_W - disc_W).norm(), 0.02) << "frame " << i << ": " << p_W.transpose();
    EXPECT_LT((p_C - truth_C[i]).norm(), 0.02) << "frame " << i;
    EXPECT_EQ(d.color(), "red");
    EXPECT_EQ(d.shape(), magpie_msgs::msg::ObjectDetection_Constants::SHAPE_DISC);
    // The centre pixel is where the true centre projects.
    const auto uv = camera.Project(truth_C[i]);
    ASSERT_TRUE(uv.has_value());
    EXPECT_LT(std::hypot(d.u() - uv->x(), d.v() - uv->y()), 1.0);
    // 0.2 m at ~5 m with f ~ 512 px: ~20 px.
    EXPECT_NEAR(d.diameter_px(), 0.2 * camera.fx / truth_C[i].z(), 1.5);
    EXPECT_GT(d.confidence(), 0.5f);
    EXPECT_LE(d.confidence(), 1.0f);
    const double stamp_s = m.header().stamp().sec() + 1e-9 * m.header().stamp().nanosec();
    const Eigen::Isometry3d T_WC = body_at(SToNs(stamp_s)) * T_BC;
    EXPECT_NEAR(m.camera_altitude(), T_WC.translation().z(), 1e-6);
  }
}

sensor_msgs::msg::Image SmallImage(const std::string& encoding, uint32_t step) {
  sensor_msgs::msg::Image img;
  img.width(64);
  img.height(48);
  img.encoding(encoding);
  img.step(step);
  img.data().assign(static_cast<size_t>(64 * 3 * 48), 90);
  return img;
}

TEST_F(ObjectDetectionTest, MalformedImagesAreCountedAndPublishNothing) {
  Start({});
  sim::CameraModel camera = sim::CameraModel::Default(64, 48);
  probe_.info->Publish(CameraInfoOf(camera));
  probe_.odometry->Publish(OdometryOf(0, BodyPose(Eigen::Vector3d(0, 0, 5), 0, 0, 0)));
  executor_.SpinSome();
  ASSERT_NE(detection_.detector(), nullptr);

  probe_.image->Publish(SmallImage("mono8", 64 * 3));  // wrong encoding
  executor_.SpinSome();
  probe_.image->Publish(SmallImage("rgb8", 64 * 3 - 1));  // step below 3 * width
  executor_.SpinSome();
  probe_.image->Publish(SmallImage("rgb8", 64 * 3 + 8));  // step larger than the data holds
  executor_.SpinSome();
  EXPECT_EQ(detection_.counters().images, 3u);
  EXPECT_EQ(detection_.counters().rejected_images, 3u);
  EXPECT_EQ(detection_.detector()->stats().bad_encoding, 1u);
  EXPECT_EQ(detection_.detector()->stats().bad_step, 2u);
  EXPECT_EQ(detection_.counters().published, 0u);
  EXPECT_TRUE(probe_.received.empty());

  // A well-formed (empty) image is accepted and published with no detections.
  probe_.image->Publish(SmallImage("bgr8", 64 * 3));
  executor_.SpinSome();
  ASSERT_EQ(probe_.received.size(), 1u);
  EXPECT_TRUE(probe_.received[0].detections().empty());
}

TEST_F(ObjectDetectionTest, ImagesWithoutCameraInfoOrPoseAreSkippedAndCounted) {
  Start({});
  probe_.image->Publish(SmallImage("rgb8", 64 * 3));
  executor_.SpinSome();
  EXPECT_EQ(detection_.counters().skipped_no_camera_info, 1u);

  probe_.info->Publish(CameraInfoOf(sim::CameraModel::Default(64, 48)));
  probe_.odometry->Publish(OdometryOf(SToNs(1.0), BodyPose(Eigen::Vector3d(0, 0, 5), 0, 0, 0)));
  executor_.SpinSome();
  sensor_msgs::msg::Image img = SmallImage("rgb8", 64 * 3);
  SetStamp(img.header().stamp(), SToNs(1.2));  // 0.2 s after the only pose: > max_pose_age_s
  probe_.image->Publish(img);
  executor_.SpinSome();
  EXPECT_EQ(detection_.counters().skipped_no_pose, 1u);
  SetStamp(img.header().stamp(), SToNs(1.05));  // within 0.1 s: held pose
  probe_.image->Publish(img);
  executor_.SpinSome();
  EXPECT_EQ(detection_.counters().skipped_no_pose, 1u);
  EXPECT_EQ(probe_.received.size(), 1u);

  // A changed CameraInfo rebuilds the detector; an unsupported model is rejected.
  probe_.info->Publish(CameraInfoOf(sim::CameraModel::Default(128, 96)));
  executor_.SpinSome();
  EXPECT_EQ(detection_.counters().detector_builds, 2u);
  EXPECT_EQ(detection_.detector()->camera().width, 128);
  sensor_msgs::msg::CameraInfo fisheye = CameraInfoOf(sim::CameraModel::Default(128, 96));
  fisheye.distortion_model("equidistant");
  probe_.info->Publish(fisheye);
  executor_.SpinSome();
  EXPECT_EQ(detection_.counters().rejected_camera_infos, 1u);
  EXPECT_EQ(detection_.counters().detector_builds, 2u);
}

TEST(ObjectDetectionComponent, MissingColorsFileFailsConfigureNamingTheParameter) {
  runtime::SimClock clock;
  runtime::Executor executor(clock);
  std::string error;
  auto context = runtime::Context::Create({"mav1", UniqueDomain(3), QosFile()}, executor, &error);
  ASSERT_TRUE(context) << error;
  ObjectDetectionComponent c;
  c.Bind(*context, "object_detection", {{"colors_file", Scalar("/nonexistent/colors.yaml")}});
  EXPECT_FALSE(c.Configure(&error));
  EXPECT_NE(error.find("colors_file"), std::string::npos) << error;

  ObjectDetectionComponent d;
  d.Bind(*context, "object_detection",
         {{"colors_file", Scalar(ColorsFile())}, {"camera_position_B_m", Sequence({"0.1", "0"})}});
  EXPECT_FALSE(d.Configure(&error));
  EXPECT_NE(error.find("camera_position_B_m"), std::string::npos) << error;

  ObjectDetectionComponent e;
  e.Bind(*context, "object_detection",
         {{"colors_file", Scalar(ColorsFile())},
          {"occlusion_mask_file", Scalar("/nonexistent/gripper_mask.png")}});
  EXPECT_FALSE(e.Configure(&error));
  EXPECT_NE(error.find("occlusion_mask_file"), std::string::npos) << error;

  ObjectDetectionComponent f;
  runtime::GivenValue zero_sigma = Scalar("0");
  zero_sigma.origin = "mav1.yaml: components.object_detection.parameters.plane_height_sigma_m";
  f.Bind(*context, "object_detection",
         {{"colors_file", Scalar(ColorsFile())}, {"plane_height_sigma_m", zero_sigma}});
  EXPECT_FALSE(f.Configure(&error));
  EXPECT_NE(error.find("plane_height_sigma_m: expected a number in [1e-06, 100] m, got 0"),
            std::string::npos)
      << error;
}

TEST(CameraMount, MatchesTheSimulatorsConvention) {
  for (const Eigen::Vector3d& rpy :
       {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.1, 0, 0), Eigen::Vector3d(0, -0.2, 0),
        Eigen::Vector3d(0, 0, 0.7), Eigen::Vector3d(0.05, 0.1, -0.3)}) {
    sim::CameraMountOptions m;
    m.p_BC_m = Eigen::Vector3d(0.1, -0.02, -0.1);
    m.rpy_offset_rad = rpy;
    EXPECT_TRUE(CameraMountT_BC(m.p_BC_m, rpy).isApprox(m.T_BC(), 1e-15)) << rpy.transpose();
  }
  // Nadir: the optical axis looks down, image right is body right (-y_B).
  const Eigen::Isometry3d t = CameraMountT_BC(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  EXPECT_TRUE((t.linear() * Eigen::Vector3d::UnitZ()).isApprox(-Eigen::Vector3d::UnitZ()));
  EXPECT_TRUE((t.linear() * Eigen::Vector3d::UnitX()).isApprox(-Eigen::Vector3d::UnitY()));
  EXPECT_TRUE((t.linear() * Eigen::Vector3d::UnitY()).isApprox(-Eigen::Vector3d::UnitX()));
}

TEST(PoseBuffer, InterpolatesHoldsAndRejects) {
  PoseBuffer b(SToNs(2.0));
  Eigen::Isometry3d T;
  EXPECT_FALSE(b.Lookup(0, SToNs(0.1), &T));
  const Eigen::Quaterniond q0 = Eigen::Quaterniond::Identity();
  const Eigen::Quaterniond q1(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitZ()));
  ASSERT_TRUE(b.Add(SToNs(1.0), Eigen::Vector3d(0, 0, 5), q0));
  ASSERT_TRUE(b.Add(SToNs(1.1), Eigen::Vector3d(1, 0, 5), q1));
  ASSERT_TRUE(b.Lookup(SToNs(1.025), SToNs(0.1), &T));
  EXPECT_TRUE(T.translation().isApprox(Eigen::Vector3d(0.25, 0, 5), 1e-12));
  EXPECT_NEAR(Eigen::AngleAxisd(T.linear()).angle(), 0.05, 1e-12);
  // Outside the interval: the nearest sample is held within max_age, never extrapolated.
  ASSERT_TRUE(b.Lookup(SToNs(1.15), SToNs(0.1), &T));
  EXPECT_TRUE(T.translation().isApprox(Eigen::Vector3d(1, 0, 5), 1e-12));
  EXPECT_FALSE(b.Lookup(SToNs(1.25), SToNs(0.1), &T));
  EXPECT_FALSE(b.Lookup(SToNs(0.85), SToNs(0.1), &T));
  // A gap: the nearest sample must be within max_age.
  ASSERT_TRUE(b.Add(SToNs(2.0), Eigen::Vector3d(2, 0, 5), q1));
  EXPECT_FALSE(b.Lookup(SToNs(1.5), SToNs(0.1), &T));
  // Out-of-order samples are inserted in order.
  ASSERT_TRUE(b.Add(SToNs(1.5), Eigen::Vector3d(7, 0, 5), q1));
  ASSERT_TRUE(b.Lookup(SToNs(1.5), SToNs(0.1), &T));
  EXPECT_TRUE(T.translation().isApprox(Eigen::Vector3d(7, 0, 5), 1e-12));
  // Bad samples are rejected and counted.
  EXPECT_FALSE(b.Add(SToNs(2.1), Eigen::Vector3d(NAN, 0, 5), q0));
  EXPECT_FALSE(b.Add(SToNs(2.1), Eigen::Vector3d(0, 0, 5), Eigen::Quaterniond(0, 0, 0, 0)));
  EXPECT_EQ(b.rejected(), 2u);
  // Older than the horizon: dropped.
  ASSERT_TRUE(b.Add(SToNs(3.6), Eigen::Vector3d(3, 0, 5), q0));
  EXPECT_FALSE(b.Lookup(SToNs(1.0), SToNs(0.1), &T));
  EXPECT_EQ(b.size(), 2u);  // 2.0 and 3.6
}

TEST(IntrinsicsFromCameraInfo, ConvertsPlumbBobAndRejectsOthers) {
  sim::CameraModel c = sim::CameraModel::Default(1024, 768);
  CameraIntrinsics k;
  ASSERT_EQ(IntrinsicsFromCameraInfo(CameraInfoOf(c), &k), "");
  EXPECT_EQ(k.width, 1024);
  EXPECT_EQ(k.fx, c.fx);
  EXPECT_EQ(k.cy, c.cy);
  EXPECT_EQ(k.k1, c.d[0]);
  EXPECT_EQ(k.k3, c.d[4]);
  sensor_msgs::msg::CameraInfo info = CameraInfoOf(c);
  info.k()[0] = 0.0;
  EXPECT_NE(IntrinsicsFromCameraInfo(info, &k), "");
  info = CameraInfoOf(c);
  info.d().assign(8, 0.01);  // rational_polynomial coefficients
  EXPECT_NE(IntrinsicsFromCameraInfo(info, &k), "");
  info = CameraInfoOf(c);
  info.distortion_model("");
  info.d().clear();
  EXPECT_EQ(IntrinsicsFromCameraInfo(info, &k), "");  // no distortion at all
  EXPECT_EQ(k.k1, 0.0);
}

}  // namespace
}  // namespace magpie::perception
