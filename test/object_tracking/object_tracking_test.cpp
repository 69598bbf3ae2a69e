// object_tracking in one process: a probe publishes ObjectDetections of a moving object (with
// fixed-seed noise) on a Context; the component runs on the lockstep executor.
#include "magpie/runtime/domain.hpp"
#include "magpie/object_tracking/object_tracking_component.hpp"

#include <unistd.h>

#include <cmath>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "magpie/runtime/context.hpp"
#include "magpie/runtime/executor.hpp"

namespace magpie::perception {
namespace {

using runtime::CallbackReturn;
using runtime::SToNs;

// A DDS domain no other concurrently running test process holds (magpie/runtime/domain.hpp).
int UniqueDomain(int offset = 0) { return runtime::ReserveLocalDomain(offset); }
std::string QosFile() { return std::string(MAGPIE_SOURCE_DIR) + "/bringup/qos_profiles.xml"; }

void SetStamp(builtin_interfaces::msg::Time& t, int64_t ns) {
  t.sec(static_cast<int32_t>(ns / runtime::kNsPerS));
  t.nanosec(static_cast<uint32_t>(ns % runtime::kNsPerS));
}

magpie_msgs::msg::ObjectDetection DetectionAt(const Eigen::Vector3d& p, const std::string& color) {
  magpie_msgs::msg::ObjectDetection d;
  d.color(color);
  d.shape(magpie_msgs::msg::ObjectDetection_Constants::SHAPE_DISC);
  d.position_world().x(p.x());
  d.position_world().y(p.y());
  d.position_world().z(p.z());
  d.confidence(1.0f);
  return d;
}

class Probe : public runtime::Component {
public:
  std::function<void(Probe&)> tick;  // every 100 ms (a 10 Hz camera)
  std::vector<magpie_msgs::msg::ObjectTracks> received;
  std::shared_ptr<runtime::Publisher<magpie_msgs::msg::ObjectDetections>> detections;
  int64_t now_ns() const { return NowNs(); }

protected:
  CallbackReturn OnConfigure() override {
    detections = CreatePublisher<magpie_msgs::msg::ObjectDetections>(
        AgentTopic("object_detections"), "sensor");
    sub_ = CreateSubscription<magpie_msgs::msg::ObjectTracks>(
        AgentTopic("object_tracks"), "sensor",
        [this](const magpie_msgs::msg::ObjectTracks& m) { received.push_back(m); });
    if (tick) timer_ = CreateTimer(0.1, [this] { tick(*this); });
    return CallbackReturn::kSuccess;
  }

private:
  std::shared_ptr<runtime::Subscription<magpie_msgs::msg::ObjectTracks>> sub_;
  std::shared_ptr<runtime::Timer> timer_;
};

class ObjectTrackingTest : public ::testing::Test {
protected:
  void SetUp() override {
    std::string error;
    // The probes stand for publishers elsewhere (a driver process, the network): through DDS,
    // where the receive-side check runs (intra_process off; the direct path: test/runtime).
    runtime::ContextOptions options{"mav1", UniqueDomain(), QosFile()};
    options.intra_process = false;
    context_ = runtime::Context::Create(options, executor_, &error);
    ASSERT_TRUE(context_) << error;
  }
  void TearDown() override {
    probe_.Shutdown();
    tracking_.Shutdown();
  }
  void Start(const runtime::GivenParameters& parameters = {}) {
    std::string error;
    tracking_.Bind(*context_, "object_tracking", parameters);
    ASSERT_TRUE(tracking_.Configure(&error)) << error;
    ASSERT_TRUE(tracking_.Activate(&error)) << error;
    probe_.Bind(*context_, "probe");
    ASSERT_TRUE(probe_.Configure(&error)) << error;
    ASSERT_TRUE(probe_.Activate(&error)) << error;
  }

  runtime::SimClock clock_;
  runtime::Executor executor_{clock_};
  std::unique_ptr<runtime::Context> context_;
  ObjectTrackingComponent tracking_;
  Probe probe_;
};

TEST_F(ObjectTrackingTest, MovingObjectGivesOneConfirmedTrackWithItsVelocity) {
  // A red disc moving at 5 km/h (1.39 m/s) diagonally, detected at 10 Hz for 3 s with 2 cm
  // noise, plus a static green disc seen in every second frame.
  const Eigen::Vector3d p0(2.0, -1.0, 0.0);
  const Eigen::Vector3d v(1.2, -0.7, 0.0);
  const Eigen::Vector3d green(-3.0, 4.0, 0.0);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.02);
  int frame = 0;
  probe_.tick = [&](Probe& p) {
    const int64_t now = p.now_ns();
    magpie_msgs::msg::ObjectDetections m;
    SetStamp(m.header().stamp(), now);
    m.header().frame_id("mav1/camera");
    m.camera_altitude(5.0);
    const Eigen::Vector3d n(noise(rng), noise(rng), noise(rng));
    m.detections().push_back(DetectionAt(p0 + v * runtime::NsToS(now) + n, "red"));
    if (frame++ % 2 == 0) m.detections().push_back(DetectionAt(green, "green"));
    p.detections->Publish(m);
  };
  Start();
  executor_.SpinLockstep(clock_, SToNs(3.0));

  ASSERT_EQ(probe_.received.size(), 30u);
  EXPECT_EQ(tracking_.counters().messages, 30u);
  EXPECT_EQ(tracking_.counters().published, 30u);
  const auto& last = probe_.received.back();
  EXPECT_EQ(last.header().frame_id(), "world");
  EXPECT_EQ(last.header().stamp().sec(), 3);
  EXPECT_EQ(last.header().stamp().nanosec(), 0u);
  int red_confirmed = 0;
  for (const auto& t : last.tracks()) {
    if (t.color() != "red") {
      EXPECT_EQ(t.color(), "green");
      continue;
    }
    ASSERT_TRUE(t.confirmed());
    ++red_confirmed;
    EXPECT_NEAR(t.velocity().x(), v.x(), 0.1);
    EXPECT_NEAR(t.velocity().y(), v.y(), 0.1);
    EXPECT_EQ(t.velocity().z(), 0.0);
    const Eigen::Vector3d truth = p0 + v * 3.0;
    EXPECT_LT(std::hypot(t.position().x() - truth.x(), t.position().y() - truth.y()), 0.05);
    EXPECT_EQ(t.hits(), 30u);
    EXPECT_EQ(t.time_since_update(), 0.0);
    // 3x3 position block of the filter covariance: symmetric, positive, below the 2 cm prior.
    const auto& c = t.position_covariance();
    for (int r = 0; r < 3; ++r) {
      EXPECT_GT(c[4 * r], 0.0);
      EXPECT_LT(c[4 * r], 0.05 * 0.05);
      for (int k = 0; k < 3; ++k) EXPECT_DOUBLE_EQ(c[3 * r + k], c[3 * k + r]);
    }
  }
  EXPECT_EQ(red_confirmed, 1);
  // The red track kept one id from its confirmation on.
  uint32_t red_id = 0;
  for (const auto& m : probe_.received) {
    for (const auto& t : m.tracks()) {
      if (t.color() != "red") continue;
      if (red_id == 0) red_id = t.id();
      EXPECT_EQ(t.id(), red_id);
    }
  }
  // The green track coasts between its detections: time_since_update is 0 or 0.1 s.
  for (const auto& t : last.tracks()) {
    if (t.color() == "green") {
      EXPECT_TRUE(t.confirmed());
      EXPECT_NEAR(t.time_since_update(), 0.1, 1e-9);  // seen in frames 0, 2, ..., 28 of 30
    }
  }
  ASSERT_NE(tracking_.tracker(), nullptr);
  EXPECT_EQ(tracking_.tracker()->stats().tracks_created, 2u);
}

TEST_F(ObjectTrackingTest, StampGoingBackwardsIsRejectedAndCounted) {
  Start();
  magpie_msgs::msg::ObjectDetections m;
  SetStamp(m.header().stamp(), SToNs(2.0));
  m.detections().push_back(DetectionAt(Eigen::Vector3d(1, 2, 0), "red"));
  probe_.detections->Publish(m);
  executor_.SpinSome();
  ASSERT_EQ(probe_.received.size(), 1u);
  ASSERT_EQ(probe_.received[0].tracks().size(), 1u);
  EXPECT_FALSE(probe_.received[0].tracks()[0].confirmed());  // tentative after one hit
  EXPECT_EQ(probe_.received[0].tracks()[0].hits(), 1u);

  SetStamp(m.header().stamp(), SToNs(1.5));
  probe_.detections->Publish(m);
  executor_.SpinSome();
  EXPECT_EQ(tracking_.counters().rejected_messages, 1u);
  EXPECT_EQ(probe_.received.size(), 1u);  // nothing published for it

  // A message with a non-finite detection never reaches the component: the runtime's check on
  // receipt drops and counts it (guarded_type.hpp; the tracker's own non-finite rejection is its
  // unit test). Nothing is published for it.
  SetStamp(m.header().stamp(), SToNs(2.1));
  m.detections()[0].position_world().x(NAN);
  probe_.detections->Publish(m);
  executor_.SpinSome();
  EXPECT_EQ(probe_.received.size(), 1u);
  EXPECT_EQ(tracking_.tracker()->stats().rejected_detections, 0u);
  ASSERT_EQ(context_->rejected().count("rt/mav1/object_detections"), 1u);
  EXPECT_EQ(context_->rejected().at("rt/mav1/object_detections").last_reason,
            "field detections[0].position_world.x is nan");
}

TEST_F(ObjectTrackingTest, InconsistentOptionsFailConfigure) {
  runtime::GivenValue hits;
  hits.scalar = "6";
  hits.origin = "test: confirm_hits";
  runtime::GivenValue window;
  window.scalar = "5";
  window.origin = "test: confirm_window";
  std::string error;
  tracking_.Bind(*context_, "object_tracking",
                 {{"confirm_hits", hits}, {"confirm_window", window}});
  EXPECT_FALSE(tracking_.Configure(&error));
  EXPECT_NE(error.find("confirm_hits"), std::string::npos) << error;
}

}  // namespace
}  // namespace magpie::perception
