// Replay fidelity (issue 15): a short simulated mission is recorded by the recorder component in
// every container (log time = the simulated clock); one agent's recorded estimator inputs
// (IMU, GNSS, VIO, magnetometer) are replayed in lockstep into a container that runs only the
// state-estimation component; its odometry, recorded again, equals the recorded one sample by
// sample, bit for bit. Also: the recording lost nothing (its magpie_recorder metadata) and a
// second replay gives the same file content (deterministic).
#include <fastdds/rtps/common/SerializedPayload.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <algorithm>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "magpie/recording/mcap_info.hpp"
#include "magpie/recording/mcap_reader.hpp"
#include "magpie/recording/replay_fidelity.hpp"
#include "magpie_msgs/msg/estimator_status.hpp"
#include "sensor_msgs/msg/imu.hpp"

namespace magpie::recording {
namespace {

template <class T>
bool Decode(const McapMessage& m, T* out) {
  typename msgs::PubSubTypeOf<T>::type type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(m.data.size()));
  std::memcpy(payload.data, m.data.data(), m.data.size());
  payload.length = static_cast<uint32_t>(m.data.size());
  return type.deserialize(&payload, out);
}

int64_t StampNs(const builtin_interfaces::msg::Time& t) {
  return static_cast<int64_t>(t.sec()) * 1000000000LL + t.nanosec();
}

// The recording holds every IMU sample the estimator took: its last estimator/status counts
// them (accepted + rejected up to the status's stamp).
void ExpectEveryImuSampleTheEstimatorTookIsRecorded(const std::string& file) {
  McapReader reader;
  std::string error;
  ASSERT_TRUE(reader.Open(file, &error)) << error;
  std::vector<int64_t> imu_stamps;
  magpie_msgs::msg::EstimatorStatus last;
  bool have_status = false;
  McapMessage m;
  while (reader.Next(&m)) {
    const std::string& topic = reader.channels().at(m.channel_id).topic;
    if (topic == "/mav1/imu") {
      sensor_msgs::msg::Imu imu;
      ASSERT_TRUE(Decode(m, &imu));
      imu_stamps.push_back(StampNs(imu.header().stamp()));
    } else if (topic == "/mav1/estimator/status") {
      ASSERT_TRUE(Decode(m, &last));
      have_status = true;
    }
  }
  ASSERT_TRUE(have_status);
  const int64_t until = StampNs(last.header().stamp());
  const auto recorded = static_cast<uint64_t>(
      std::count_if(imu_stamps.begin(), imu_stamps.end(), [until](int64_t t) { return t <= until; }));
  EXPECT_EQ(recorded, last.imu_accepted() + last.imu_rejected())
      << "IMU samples up to " << 1e-9 * until << " s: the recorder missed some the estimator took";
}

TEST(ReplayFidelity, LockstepReplayIntoTheEstimatorAloneGivesTheRecordedOdometryBitForBit) {
  FidelityOptions f;
  f.scenario_file = std::string(MAGPIE_SOURCE_DIR) + "/bringup/scenarios/two_agents_small.yaml";
  f.sim_time_s = 20.0;
  f.work_dir = std::string(MAGPIE_BINARY_DIR) + "/tmp_replay_fidelity_" + std::to_string(getpid());
  std::string error;
  RecordedMission mission;
  ASSERT_TRUE(RecordMission(f, &mission, &error)) << error;
  EXPECT_EQ(mission.outcome, "time_limit");
  std::map<std::string, std::string>& files = mission.files;
  ASSERT_EQ(files.count("mav1"), 1u);

  // The recording is complete: closed by the recorder, nothing dropped, the inputs there.
  McapFileInfo info;
  ASSERT_TRUE(ReadMcapInfo(files["mav1"], &info, &error)) << error;
  ASSERT_TRUE(info.recorder.has_value()) << FormatMcapInfo(info);
  EXPECT_EQ(info.recorder->dropped, 0u);
  for (const char* topic : {"/mav1/imu", "/mav1/gnss/fix", "/mav1/vio/odometry",
                            "/mav1/magnetic_field", "/mav1/odometry"}) {
    EXPECT_GT(info.recorder->written_by_topic[topic], 0u) << topic;
  }
  // 20 s of IMU at 200 Hz, every sample the estimator took.
  EXPECT_GE(info.recorder->written_by_topic["/mav1/imu"], 3990u);
  ExpectEveryImuSampleTheEstimatorTookIsRecorded(files["mav1"]);

  std::vector<OdometrySample> original;
  ASSERT_TRUE(ReadOdometry(files["mav1"], "/mav1/odometry", &original, &error)) << error;
  ASSERT_GT(original.size(), 2000u) << "the estimator published for most of the run";

  EstimatorReplayOptions r;
  r.fidelity = f;
  r.agent = "mav1";
  r.log = files["mav1"];
  r.output = f.work_dir + "/replay_mav1.mcap";
  ReplayStats stats;
  ASSERT_TRUE(ReplayEstimator(r, &stats, &error)) << error;
  EXPECT_EQ(stats.backwards, 0u);
  EXPECT_GT(stats.instants, 3990u);
  std::vector<OdometrySample> replayed;
  ASSERT_TRUE(ReadOdometry(r.output, "/mav1/odometry", &replayed, &error)) << error;
  const OdometryComparison c = CompareOdometry(original, replayed);
  std::fprintf(stderr, "mav1 lockstep replay: %s\n", c.Summary().c_str());
  EXPECT_EQ(c.missing, 0u);
  EXPECT_EQ(c.extra, 0u);
  EXPECT_EQ(c.duplicates, 0u);
  EXPECT_EQ(c.matched, original.size());
  EXPECT_EQ(c.bit_identical, c.matched) << "lockstep: the same bytes";
  EXPECT_EQ(c.max_position_diff_m, 0.0);

  // Deterministic: a second replay gives the same odometry.
  r.output = f.work_dir + "/replay_mav1_again.mcap";
  ASSERT_TRUE(ReplayEstimator(r, &stats, &error)) << error;
  std::vector<OdometrySample> again;
  ASSERT_TRUE(ReadOdometry(r.output, "/mav1/odometry", &again, &error)) << error;
  const OdometryComparison c2 = CompareOdometry(replayed, again);
  EXPECT_EQ(c2.bit_identical, replayed.size());
  EXPECT_EQ(c2.missing + c2.extra, 0u);
  std::filesystem::remove_all(f.work_dir);
}

}  // namespace
}  // namespace magpie::recording
