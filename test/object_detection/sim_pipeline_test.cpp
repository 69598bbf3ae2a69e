// The three adapters behind the simulator (sim/bridge's SimBridge) in one process on the
// lockstep executor: the simulator's camera, camera_info and gripper MCU feed object_detection,
// object_tracking and gripper exactly as in a container. State estimation is not part of this
// test: a relay republishes the simulator's ground-truth odometry on rt/mav1/odometry.
#include <unistd.h>

#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "magpie/runtime/domain.hpp"
#include "magpie/gripper/gripper_component.hpp"
#include "magpie/object_detection/object_detection_component.hpp"
#include "magpie/object_tracking/object_tracking_component.hpp"
#include "magpie/runtime/context.hpp"
#include "magpie/runtime/executor.hpp"
#include "magpie/sim/sim_bridge.hpp"

namespace magpie {
namespace {

using runtime::CallbackReturn;
using runtime::SToNs;

int UniqueDomain(int offset = 0) { return runtime::ReserveLocalDomain(offset); }
std::string QosFile() { return std::string(MAGPIE_SOURCE_DIR) + "/bringup/qos_profiles.xml"; }

int64_t StampNs(const builtin_interfaces::msg::Time& t) {
  return static_cast<int64_t>(t.sec()) * runtime::kNsPerS + t.nanosec();
}

runtime::GivenValue Scalar(const std::string& v) {
  runtime::GivenValue g;
  g.scalar = v;
  g.origin = "test";
  return g;
}

// Relays truth odometry to the agent's odometry topic; records detections, tracks, gripper state;
// sends one MAGNETIZE command at `magnetize_at_s`.
class Probe : public runtime::Component {
public:
  std::vector<magpie_msgs::msg::ObjectDetections> detections;
  std::vector<magpie_msgs::msg::ObjectTracks> tracks;
  std::vector<magpie_msgs::msg::GripperState> states;
  std::map<int64_t, double> truth_z;  // stamp -> base_link z [m]
  std::vector<std::pair<int64_t, int64_t>> images;  // (header stamp, received at) [ns]
  double magnetize_at_s = 3.0;

protected:
  CallbackReturn OnConfigure() override {
    odometry_ = CreatePublisher<nav_msgs::msg::Odometry>(AgentTopic("odometry"), "sensor");
    command_ =
        CreatePublisher<magpie_msgs::msg::GripperCommand>(AgentTopic("gripper_command"), "command");
    truth_ = CreateSubscription<nav_msgs::msg::Odometry>(
        "rt/truth/mav1/odometry", "sensor", [this](const nav_msgs::msg::Odometry& m) {
          truth_z[StampNs(m.header().stamp())] = m.pose().pose().position().z();
          odometry_->Publish(m);
        });
    detections_ = CreateSubscription<magpie_msgs::msg::ObjectDetections>(
        AgentTopic("object_detections"), "sensor",
        [this](const magpie_msgs::msg::ObjectDetections& m) { detections.push_back(m); });
    tracks_ = CreateSubscription<magpie_msgs::msg::ObjectTracks>(
        AgentTopic("object_tracks"), "sensor",
        [this](const magpie_msgs::msg::ObjectTracks& m) { tracks.push_back(m); });
    images_ = CreateSubscription<sensor_msgs::msg::Image>(
        AgentTopic("camera/image_raw"), "sensor", [this](const sensor_msgs::msg::Image& m) {
          images.emplace_back(StampNs(m.header().stamp()), NowNs());
        });
    states_ = CreateSubscription<magpie_msgs::msg::GripperState>(
        AgentTopic("gripper/state"), "sensor",
        [this](const magpie_msgs::msg::GripperState& m) { states.push_back(m); });
    timer_ = CreateTimer(magnetize_at_s, [this] {
      if (sent_) return;
      sent_ = true;
      magpie_msgs::msg::GripperCommand c;
      c.action(magpie_msgs::msg::GripperCommand_Constants::ACTION_MAGNETIZE);
      command_->Publish(c);
    });
    return CallbackReturn::kSuccess;
  }

private:
  bool sent_ = false;
  std::shared_ptr<runtime::Publisher<nav_msgs::msg::Odometry>> odometry_;
  std::shared_ptr<runtime::Publisher<magpie_msgs::msg::GripperCommand>> command_;
  std::shared_ptr<runtime::Subscription<nav_msgs::msg::Odometry>> truth_;
  std::shared_ptr<runtime::Subscription<magpie_msgs::msg::ObjectDetections>> detections_;
  std::shared_ptr<runtime::Subscription<magpie_msgs::msg::ObjectTracks>> tracks_;
  std::shared_ptr<runtime::Subscription<magpie_msgs::msg::GripperState>> states_;
  std::shared_ptr<runtime::Subscription<sensor_msgs::msg::Image>> images_;
  std::shared_ptr<runtime::Timer> timer_;
};

TEST(SimPipeline, SimulatorCameraAndGripperThroughTheAdapters) {
  // One MAV hovering 5 m above the ground (the simulator's built-in hover climbs 2 m above the
  // start) with a red disc 0.4 m ahead of it.
  const auto loaded = sim::LoadScenarioString(R"(name: adapters
seed: 3
time_limit_s: 100
arena:
  boundary: [[0, 0], [20, 0], [20, 20], [0, 20]]
drop_zone: {center: [2, 2], size: [2, 2]}
agents:
  - {id: mav1, start: [5, 5, 3]}
objects:
  - {kind: static, color: red, diameter_m: 0.2, position: [5.4, 5.2]}
)",
                                              "test");
  ASSERT_TRUE(loaded.ok()) << loaded.ErrorText();
  runtime::SimClock clock;
  runtime::Executor executor(clock);
  std::string error;
  auto context = runtime::Context::Create({"mav1", UniqueDomain(5), QosFile()}, executor, &error);
  ASSERT_TRUE(context) << error;

  perception::ObjectDetectionComponent detection;
  detection.Bind(
      *context, "object_detection",
      {{"colors_file", Scalar(std::string(MAGPIE_SOURCE_DIR) + "/bringup/config/colors.yaml")},
       {"object_height_m", Scalar("0.01")}});  // the simulator's disc thickness
  perception::ObjectTrackingComponent tracking;
  tracking.Bind(*context, "object_tracking");
  gripper::GripperComponent gripper;
  gripper.Bind(*context, "gripper");
  Probe probe;
  probe.Bind(*context, "probe");
  sim::SimBridge bridge(*loaded.scenario);
  bridge.Bind(*context, "sim",
              {{"idle_command", Scalar("hover")},
               {"truth_rate_hz", Scalar("400")},
               {"camera_rate_hz", Scalar("10")},
               {"stop_when_finished", Scalar("false")}});
  for (runtime::Component* c :
       std::vector<runtime::Component*>{&detection, &tracking, &gripper, &probe, &bridge}) {
    ASSERT_TRUE(c->Configure(&error)) << error;
    ASSERT_TRUE(c->Activate(&error)) << error;
  }
  executor.SpinLockstep(clock, SToNs(6.0));

  const Eigen::Vector3d truth = bridge.world().objects().at(0).p_W;
  EXPECT_EQ(detection.counters().rejected_images, 0u);
  EXPECT_LE(detection.counters().skipped_no_pose, 1u);  // the first frame, before any odometry
  EXPECT_EQ(detection.counters().detector_builds, 1u);
  ASSERT_GE(probe.detections.size(), 50u);
  // Once the hover has settled (after 3 s): one red detection per frame, within 2 cm.
  int settled = 0;
  for (const auto& m : probe.detections) {
    if (m.header().stamp().sec() < 3) continue;
    ++settled;
    ASSERT_EQ(m.detections().size(), 1u) << "at " << m.header().stamp().sec();
    const auto& p = m.detections()[0].position_world();
    EXPECT_LT((Eigen::Vector3d(p.x(), p.y(), p.z()) - truth).norm(), 0.02);
    EXPECT_EQ(m.detections()[0].color(), "red");
    // Level hover: the camera is 0.10 m below base_link.
    const auto z = probe.truth_z.find(StampNs(m.header().stamp()));
    ASSERT_NE(z, probe.truth_z.end());
    EXPECT_NEAR(m.camera_altitude(), z->second - 0.10, 0.005);
  }
  EXPECT_GE(settled, 25);
  // The camera: stamped at exposure (every 0.1 s), published camera_latency_s (0.03 s) later,
  // rendered meanwhile on a render thread.
  ASSERT_GE(probe.images.size(), 55u);
  for (size_t i = 0; i < probe.images.size(); ++i) {
    const auto& [stamp, received] = probe.images[i];
    if (i >= 2) {
      EXPECT_EQ(stamp - probe.images[i - 1].first, SToNs(0.1)) << stamp;
    }
    EXPECT_EQ(received - stamp, SToNs(0.03)) << stamp;
  }
  // One confirmed track at the disc, not moving.
  ASSERT_FALSE(probe.tracks.empty());
  const auto& last = probe.tracks.back().tracks();
  ASSERT_EQ(last.size(), 1u);
  EXPECT_TRUE(last[0].confirmed());
  EXPECT_LT(std::hypot(last[0].position().x() - truth.x(), last[0].position().y() - truth.y()),
            0.02);
  EXPECT_LT(std::hypot(last[0].velocity().x(), last[0].velocity().y()), 0.05);
  // The gripper: one pulse, the simulated magnet switched on, no contact in the air.
  EXPECT_EQ(gripper.counters().pulses, 1u);
  EXPECT_EQ(gripper.counters().rejected_samples, 0u);
  ASSERT_GE(probe.states.size(), 250u);  // 50 Hz
  EXPECT_EQ(probe.states.back().magnet(), magpie_msgs::msg::GripperState_Constants::MAGNET_ON);
  int on_contacts = 0;
  for (const auto& s : probe.states) {
    if (s.magnet() == magpie_msgs::msg::GripperState_Constants::MAGNET_ON && s.contact()) {
      ++on_contacts;
    }
  }
  EXPECT_EQ(on_contacts, 0);
  for (runtime::Component* c :
       std::vector<runtime::Component*>{&bridge, &probe, &gripper, &tracking, &detection}) {
    c->Shutdown();
  }
}

}  // namespace
}  // namespace magpie
