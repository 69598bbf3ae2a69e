// The recorder: its queue's drop policy, its topic selection, the rosbag2 QoS metadata, and a
// recording of a short simulated mission (every topic discovered, images dropped first when the
// writer falls behind, the file's structure).
#include "magpie/recording/recorder.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <thread>

#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/common/SerializedPayload.h>

#include <map>
#include <set>

#include "magpie/msgs/schemas.hpp"
#include "magpie/recording/mcap_reader.hpp"
#include "magpie/recording/mcap_writer.hpp"
#include "sensor_msgs/msg/image.hpp"
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include "magpie/recording/record_queue.hpp"
#include "magpie/recording/recorder_component.hpp"
#include "magpie/recording/replayer.hpp"
#include "magpie/runtime/context.hpp"
#include "magpie/runtime/executor.hpp"
#include "magpie_msgs/msg/agent_state.hpp"
#include "nav_msgs/msg/odometry.hpp"
#include "rosgraph_msgs/msg/clock.hpp"
#include "magpie/recording/selection.hpp"
#include "magpie/runtime/domain.hpp"
#include "magpie/sim/mission_runner.hpp"

namespace magpie::recording {
namespace {

RecordedSample Sample(const std::string& topic, size_t bytes, bool bulk) {
  RecordedSample s;
  s.topic = topic;
  s.data.assign(bytes, 0x5a);
  s.bulk = bulk;
  return s;
}

TEST(RecordQueue, ImagesAreDroppedFirstOldestFirst) {
  RecordQueue q(1000);
  EXPECT_TRUE(q.Push(Sample("rt/mav1/camera/image_raw", 400, true)));   // image 1
  EXPECT_TRUE(q.Push(Sample("rt/mav1/odometry", 100, false)));
  EXPECT_TRUE(q.Push(Sample("rt/mav1/camera/image_raw", 400, true)));   // image 2
  // 900 queued: a 300-byte state needs room: the oldest image goes.
  EXPECT_TRUE(q.Push(Sample("rt/swarm/agent_state", 300, false)));
  const auto s = q.stats();
  EXPECT_EQ(s.dropped, 1u);
  EXPECT_EQ(s.dropped_by_topic.at("rt/mav1/camera/image_raw"), 1u);
  RecordedSample out;
  ASSERT_TRUE(q.Pop(&out, std::chrono::milliseconds(0)));
  EXPECT_EQ(out.topic, "rt/mav1/odometry");  // order of what is left is kept
  ASSERT_TRUE(q.Pop(&out, std::chrono::milliseconds(0)));
  EXPECT_EQ(out.topic, "rt/mav1/camera/image_raw");
  ASSERT_TRUE(q.Pop(&out, std::chrono::milliseconds(0)));
  EXPECT_EQ(out.topic, "rt/swarm/agent_state");
  EXPECT_FALSE(q.Pop(&out, std::chrono::milliseconds(0)));
}

TEST(RecordQueue, WithoutImagesToDropTheIncomingSampleIsDroppedAndCounted) {
  RecordQueue q(250);
  EXPECT_TRUE(q.Push(Sample("rt/mav1/odometry", 200, false)));
  EXPECT_FALSE(q.Push(Sample("rt/mav1/imu", 100, false)));
  EXPECT_FALSE(q.Push(Sample("rt/mav1/camera/image_raw", 1000, true)));  // larger than the bound
  EXPECT_EQ(q.stats().dropped, 2u);
  EXPECT_EQ(q.stats().pushed, 1u);
  q.Close();
  EXPECT_FALSE(q.Push(Sample("rt/mav1/imu", 1, false)));  // closed: dropped, counted
  RecordedSample out;
  EXPECT_TRUE(q.Pop(&out, std::chrono::milliseconds(0)));  // drained after Close
  EXPECT_FALSE(q.Pop(&out, std::chrono::milliseconds(0)));
  EXPECT_EQ(q.stats().dropped, 3u);
}

TEST(TopicFilter, AgentScopeIncludeAndExclude) {
  TopicFilter f;
  std::string error;
  ASSERT_TRUE(f.Init({{}, "rt/mav1/camera/.*", "mav1", false}, &error)) << error;
  EXPECT_TRUE(f.Selected("rt/mav1/odometry"));
  EXPECT_TRUE(f.Selected("rt/swarm/agent_state"));
  EXPECT_FALSE(f.Selected("rt/mav2/odometry"));          // another agent's
  EXPECT_FALSE(f.Selected("rt/mav1/camera/image_raw"));  // excluded
  ASSERT_TRUE(f.Init({{"rt/.*/odometry"}, "", "mav1", true}, &error)) << error;
  EXPECT_TRUE(f.Selected("rt/mav2/odometry"));
  EXPECT_FALSE(f.Selected("rt/swarm/agent_state"));  // not included
  EXPECT_FALSE(f.Init({{"rt/("}, "", "", false}, &error));
  EXPECT_NE(error.find("topics: expected regular expressions"), std::string::npos) << error;
}

TEST(RosbagQos, OfferedQosProfilesAsRosbag2WritesThem) {
  OfferedQos state;  // magpie's "state" profile: best effort, volatile, deadline, lifespan
  state.deadline_s = 0.5;
  state.lifespan_s = 1.0;
  state.manual_by_topic = true;
  state.lease_s = 2.0;
  OfferedQos latched;
  latched.reliable = true;
  latched.transient_local = true;
  EXPECT_EQ(RosbagOfferedQosYaml({state, latched}),
            "- history: 3\n  depth: 0\n  reliability: 2\n  durability: 2\n"
            "  deadline:\n    sec: 0\n    nsec: 500000000\n"
            "  lifespan:\n    sec: 1\n    nsec: 0\n  liveliness: 3\n"
            "  liveliness_lease_duration:\n    sec: 2\n    nsec: 0\n"
            "  avoid_ros_namespace_conventions: false\n"
            "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 1\n"
            "  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n"
            "  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n  liveliness: 1\n"
            "  liveliness_lease_duration:\n    sec: 2147483647\n    nsec: 4294967295\n"
            "  avoid_ros_namespace_conventions: false\n");
}

TEST(Recorder, OptionsAreValidated) {
  std::string error;
  RecorderOptions o;
  o.compression = "gzip";
  EXPECT_EQ(Recorder::Create(o, &error), nullptr);
  EXPECT_NE(error.find("compression: expected zstd, lz4 or none, got 'gzip'"), std::string::npos);
  o = RecorderOptions();
  o.domain_id = 300;
  EXPECT_EQ(Recorder::Create(o, &error), nullptr);
  EXPECT_NE(error.find("domain"), std::string::npos);
  o = RecorderOptions();
  o.topics.exclude = "(";
  EXPECT_EQ(Recorder::Create(o, &error), nullptr);
  EXPECT_NE(error.find("exclude: expected a regular expression"), std::string::npos);
}

// A short simulated mission on a domain of its own, recorded by a participant that only
// discovers it: every flight-stack topic arrives, non-image samples are never dropped, and the
// file is a complete MCAP (magic at both ends, summary present).
TEST(Recorder, RecordsASimulatedMissionItOnlyDiscovers) {
  std::string error;
  const int domain = runtime::ReserveLocalDomain(7, &error);
  ASSERT_GE(domain, 0) << error;
  const std::string file = std::string(MAGPIE_BINARY_DIR) + "/tmp_record_" + std::to_string(getpid()) + ".mcap";
  RecorderOptions o;
  o.output = file;
  o.domain_id = domain;
  o.qos_file = std::string(MAGPIE_SOURCE_DIR) + "/bringup/qos_profiles.xml";
  o.queue_bytes = 64ull << 20;  // the lockstep mission runs faster than real time: images pile up
  auto recorder = Recorder::Create(o, &error);
  ASSERT_TRUE(recorder) << error;
  ASSERT_TRUE(recorder->Start(&error)) << error;

  sim::MissionRunOptions m;
  m.scenario_file = std::string(MAGPIE_SOURCE_DIR) + "/bringup/scenarios/two_agents_small.yaml";
  m.progress_period_s = 0.0;
  m.time_limit_s = 15.0;
  m.speed = 4.0;  // paced, so the recorder sees the run as a real one would
  m.domain_id = domain;
  m.work_dir = std::string(MAGPIE_BINARY_DIR) + "/tmp_record_run_" + std::to_string(getpid());
  sim::MissionReport report;
  ASSERT_TRUE(sim::RunMission(m, &report, &error)) << error;
  ASSERT_TRUE(recorder->Stop(&error)) << error;

  const RecorderStats s = recorder->stats();
  for (const auto& [topic, t] : s.topics) {
    std::fprintf(stderr, "%8llu %6llu  %s [%s]\n", static_cast<unsigned long long>(t.recorded),
                 static_cast<unsigned long long>(t.dropped), topic.c_str(), t.type.c_str());
    if (topic.find("image_raw") == std::string::npos) {
      EXPECT_EQ(t.dropped, 0u) << topic;
    }
  }
  for (const char* topic : {"rt/mav1/odometry", "rt/mav2/imu", "rt/swarm/agent_state",
                            "rt/mav1/position_reference", "rt/mav1/mission_status",
                            "rt/mav2/camera/image_raw", "rt/clock"}) {
    if (std::string(topic) == "rt/clock") continue;  // in process: no rt/clock is published
    ASSERT_TRUE(s.topics.count(topic)) << topic;
    EXPECT_GT(s.topics.at(topic).recorded, 0u) << topic;
  }
  EXPECT_EQ(s.topics.at("rt/swarm/agent_state").type, "magpie_msgs::msg::dds_::AgentState_");
  ASSERT_EQ(s.files.size(), 1u);
  std::ifstream in(file, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string magic("\x89MCAP0\r\n", 8);
  ASSERT_GT(bytes.size(), 1000u);
  EXPECT_EQ(bytes.substr(0, 8), magic);
  EXPECT_EQ(bytes.substr(bytes.size() - 8), magic);
  EXPECT_NE(bytes.find("offered_qos_profiles"), std::string::npos);
  EXPECT_NE(bytes.find("IDL: magpie_msgs/msg/AgentState"), std::string::npos);
  std::remove(file.c_str());
}

// The component in a container's place: each activation records to its own file (a pause and
// resume never overwrites the first log), and both files are complete.
TEST(RecorderComponent, EachActivationWritesItsOwnCompleteFile) {
  std::string error;
  const int domain = runtime::ReserveLocalDomain(9, &error);
  ASSERT_GE(domain, 0) << error;
  runtime::SimClock clock;
  runtime::Executor executor(clock);
  auto ctx = runtime::Context::Create(
      {"mav1", domain, std::string(MAGPIE_SOURCE_DIR) + "/bringup/qos_profiles.xml"}, executor, &error);
  ASSERT_TRUE(ctx) << error;
  const std::string stem = std::string(MAGPIE_BINARY_DIR) + "/tmp_recorder_component_" + std::to_string(getpid());
  runtime::GivenParameters params;
  runtime::GivenValue out;
  out.scalar = stem + ".mcap";
  out.origin = "test: output_path";
  params["output_path"] = out;
  RecorderComponent c;
  c.Bind(*ctx, "recorder", params);
  ASSERT_TRUE(c.Configure(&error)) << error;
  ASSERT_TRUE(c.Activate(&error)) << error;
  ASSERT_TRUE(c.Deactivate(&error)) << error;
  ASSERT_TRUE(c.Activate(&error)) << error;
  ASSERT_TRUE(c.Deactivate(&error)) << error;
  const std::string magic("\x89MCAP0\r\n", 8);
  for (const std::string& f : {stem + ".mcap", stem + "_1.mcap"}) {
    std::ifstream in(f, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    ASSERT_GE(bytes.size(), 16u) << f;
    EXPECT_EQ(bytes.substr(0, 8), magic) << f;
    EXPECT_EQ(bytes.substr(bytes.size() - 8), magic) << f << ": closed with its summary";
    std::remove(f.c_str());
  }
  c.Shutdown();
}

// --split-size: files rotate once they pass the size, each one complete, nothing lost between.
TEST(Recorder, SplitsBySizeIntoCompleteFilesWithoutLosingSamples) {
  namespace fdds = eprosima::fastdds::dds;
  std::string error;
  const int domain = runtime::ReserveLocalDomain(10, &error);
  ASSERT_GE(domain, 0) << error;
  const std::string stem = std::string(MAGPIE_BINARY_DIR) + "/tmp_split_" + std::to_string(getpid());
  RecorderOptions o;
  o.output = stem + ".mcap";
  o.domain_id = domain;
  o.compression = "none";
  o.chunk_bytes = 256 * 1024;
  o.split_bytes = 1000000;
  auto recorder = Recorder::Create(o, &error);
  ASSERT_TRUE(recorder) << error;
  ASSERT_TRUE(recorder->Start(&error)) << error;
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipant* p = factory->create_participant(domain, fdds::PARTICIPANT_QOS_DEFAULT);
  fdds::TypeSupport type(new sensor_msgs::msg::ImagePubSubType());
  type.register_type(p);
  fdds::Topic* topic = p->create_topic("rt/mav1/camera/image_raw", type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::DataWriterQos q = fdds::DATAWRITER_QOS_DEFAULT;
  q.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  q.history().kind = fdds::KEEP_ALL_HISTORY_QOS;
  q.publish_mode().kind = fdds::SYNCHRONOUS_PUBLISH_MODE;
  q.endpoint().history_memory_policy = eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
  fdds::DataWriter* w = p->create_publisher(fdds::PUBLISHER_QOS_DEFAULT)->create_datawriter(topic, q);
  ASSERT_NE(w, nullptr);
  for (int i = 0; i < 500 && recorder->subscribed() < 1; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  fdds::PublicationMatchedStatus matched;
  for (int i = 0; i < 500 && (w->get_publication_matched_status(matched), matched.current_count < 1); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_EQ(matched.current_count, 1);
  sensor_msgs::msg::Image img;
  img.width(100);
  img.height(100);
  img.encoding("mono8");
  img.data().assign(10000 * 10, 7);  // 100 kB
  for (int i = 0; i < 50; ++i) {
    img.header().stamp().sec(i);
    ASSERT_TRUE(w->write(&img));
  }
  w->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(5, 0));
  p->delete_contained_entities();
  factory->delete_participant(p);
  ASSERT_TRUE(recorder->Stop(&error)) << error;
  const RecorderStats s = recorder->stats();
  EXPECT_EQ(s.recorded, 50u);
  EXPECT_EQ(s.dropped, 0u);
  ASSERT_GE(s.files.size(), 4u);  // 5 MB in files of about 1 MB
  uint64_t messages = 0;
  for (const auto& f : s.files) {
    McapReader reader;
    ASSERT_TRUE(reader.Open(f, &error)) << error;
    McapMessage m;
    while (reader.Next(&m)) ++messages;
    EXPECT_TRUE(reader.error().empty()) << reader.error();
    EXPECT_FALSE(reader.truncated()) << f << ": closed with its summary";
    std::remove(f.c_str());
  }
  EXPECT_EQ(messages, 50u);
}

template <class T>
std::vector<uint8_t> Cdr(T& msg) {
  typename magpie::msgs::PubSubTypeOf<T>::type type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&msg)());
  EXPECT_TRUE(type.serialize(&msg, &payload));
  return std::vector<uint8_t>(payload.data, payload.data + payload.length);
}

// What the recorder in a container files, tapping that container's publishers or not.
struct TapRun {
  uint64_t image_dds_writes = 0;  // images the publisher wrote to DDS
  uint64_t tapped = 0;
  std::map<std::string, std::vector<std::vector<uint8_t>>> messages;  // by channel
  std::map<std::string, std::string> qos;                             // by channel
};

TapRun RecordAContainer(bool tap) {
  TapRun run;
  std::string error;
  const int domain = runtime::ReserveLocalDomain(11, &error);
  EXPECT_GE(domain, 0) << error;
  const std::string qos = std::string(MAGPIE_SOURCE_DIR) + "/bringup/qos_profiles.xml";
  runtime::SimClock clock;
  runtime::Executor executor(clock);
  auto mav1 = runtime::Context::Create({"mav1", domain, qos}, executor, &error);
  runtime::SimClock clock2;
  runtime::Executor executor2(clock2);
  auto mav2 = runtime::Context::Create({"mav2", domain, qos}, executor2, &error);
  EXPECT_TRUE(mav1 && mav2) << error;
  runtime::Publisher<sensor_msgs::msg::Image> images(*mav1, "rt/mav1/camera/image_raw", "sensor", nullptr);
  runtime::Publisher<magpie_msgs::msg::AgentState> state1(*mav1, "rt/swarm/agent_state", "state", nullptr);
  runtime::Publisher<magpie_msgs::msg::AgentState> state2(*mav2, "rt/swarm/agent_state", "state", nullptr);

  const std::string file = std::string(MAGPIE_BINARY_DIR) + "/tmp_tap_" + std::to_string(getpid()) +
                           (tap ? "_tap" : "_dds") + ".mcap";
  RecorderOptions o;
  o.output = file;
  o.domain_id = domain;
  o.qos_file = qos;
  o.compression = "none";
  o.topics.agent = "mav1";
  if (tap) o.tap_context = mav1.get();
  auto recorder = Recorder::Create(o, &error);
  EXPECT_TRUE(recorder) << error;
  EXPECT_TRUE(recorder->Start(&error)) << error;
  std::string missing;
  EXPECT_TRUE(recorder->WaitForTopics({"rt/mav1/camera/image_raw", "rt/swarm/agent_state"}, 10.0, &missing))
      << missing;
  // The recorder's agent_state reader and both agents' writers (mav1's and mav2's) have matched
  // each other, on both sides (a best-effort sample to a reader not yet matched is lost); without
  // the tap, its image reader and the camera's writer too.
  auto matched = [&] {
    return state1.matched_readers() == 1 && state2.matched_readers() == 1 &&
           recorder->matched_writers("rt/swarm/agent_state") == 2 &&
           (tap || (images.matched_readers() == 1 &&
                    recorder->matched_writers("rt/mav1/camera/image_raw") == 1));
  };
  for (int i = 0; i < 1000 && !matched(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_TRUE(matched());
  constexpr int kN = 20;
  for (int i = 0; i < kN; ++i) {
    auto img = images.Loan();
    img->header().stamp().sec(i);
    img->width(64);
    img->height(48);
    img->encoding("mono8");
    img->step(64);
    img->data().assign(64 * 48, static_cast<uint8_t>(i));
    EXPECT_TRUE(images.Publish(std::move(img)));
    magpie_msgs::msg::AgentState s;
    s.agent_id("mav1");
    s.battery_percentage(1.0f - 0.01f * i);
    EXPECT_TRUE(state1.Publish(s));
    s.agent_id("mav2");
    EXPECT_TRUE(state2.Publish(s));
  }
  const uint64_t expected = 3 * kN;
  for (int i = 0; i < 1000 && recorder->stats().recorded < expected; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_TRUE(recorder->Stop(&error)) << error;
  const RecorderStats st = recorder->stats();
  EXPECT_EQ(st.recorded, expected);
  EXPECT_EQ(st.dropped, 0u);
  EXPECT_EQ(st.unserialisable, 0u);
  run.tapped = st.tapped;
  run.image_dds_writes = images.published() - images.dds_skipped();
  McapReader reader;
  EXPECT_TRUE(reader.Open(file, &error)) << error;
  McapMessage m;
  while (reader.Next(&m)) {
    const McapChannel& c = reader.channels().at(m.channel_id);
    run.messages[c.topic].push_back(m.data);
    run.qos[c.topic] = c.metadata.count("offered_qos_profiles") ? c.metadata.at("offered_qos_profiles") : "";
  }
  EXPECT_TRUE(reader.error().empty()) << reader.error();
  std::remove(file.c_str());
  return run;
}

size_t Count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// In a container, the recorder takes the container's own samples from its publishers: the
// camera's images are never written to DDS, each sample is in the file once (the team topic's
// DDS reader skips the tapped writer, keeps the other agent's), and the bytes are the ones the
// wire would carry. The negative control records the same through DDS only.
TEST(Recorder, TapsTheContainersPublishersWithoutDdsAndWithoutDuplicates) {
  const TapRun dds = RecordAContainer(false);
  const TapRun tapped = RecordAContainer(true);
  EXPECT_EQ(dds.image_dds_writes, 20u) << "through DDS, every image is written for the recorder";
  EXPECT_EQ(dds.tapped, 0u);
  EXPECT_EQ(tapped.image_dds_writes, 0u) << "tapped, no image goes on DDS";
  EXPECT_EQ(tapped.tapped, 40u) << "mav1's 20 images and 20 states";
  for (const TapRun* run : {&dds, &tapped}) {
    ASSERT_EQ(run->messages.count("/mav1/camera/image_raw"), 1u);
    const auto& images = run->messages.at("/mav1/camera/image_raw");
    ASSERT_EQ(images.size(), 20u);
    for (int i = 0; i < 20; ++i) {
      sensor_msgs::msg::Image img;
      img.header().stamp().sec(i);
      img.width(64);
      img.height(48);
      img.encoding("mono8");
      img.step(64);
      img.data().assign(64 * 48, static_cast<uint8_t>(i));
      EXPECT_EQ(images[i], Cdr(img)) << "image " << i;
    }
    const auto& states = run->messages.at("/swarm/agent_state");
    EXPECT_EQ(states.size(), 40u) << "20 of each agent, none twice";
    EXPECT_EQ(std::set<std::vector<uint8_t>>(states.begin(), states.end()).size(), 40u);
    EXPECT_EQ(Count(run->qos.at("/mav1/camera/image_raw"), "- history"), 1u) << "one writer";
    EXPECT_EQ(Count(run->qos.at("/swarm/agent_state"), "- history"), 2u) << "two writers";
  }
  auto sorted = [](std::map<std::string, std::vector<std::vector<uint8_t>>> m) {
    for (auto& [channel, v] : m) std::sort(v.begin(), v.end());  // two writers interleave
    return m;
  };
  EXPECT_EQ(sorted(dds.messages), sorted(tapped.messages));
  EXPECT_EQ(dds.qos, tapped.qos) << "the same offered QoS from discovery and from the writer";
}

TEST(Replay, RemapAndQosParsing) {
  std::map<std::string, std::string> remap;
  std::string error;
  ASSERT_TRUE(ParseRemap("/mav1/odometry:=/mav9/odometry", &remap, &error));
  ASSERT_TRUE(ParseRemap("rt/a/b:=rt/c/d", &remap, &error));
  EXPECT_EQ(remap.at("rt/mav1/odometry"), "rt/mav9/odometry");
  EXPECT_EQ(remap.at("rt/a/b"), "rt/c/d");
  EXPECT_FALSE(ParseRemap("/mav1/odometry", &remap, &error));
  EXPECT_NE(error.find("expected FROM:=TO"), std::string::npos);
  OfferedQos latched;
  latched.reliable = latched.transient_local = true;
  const ReplayQos q = ParseOfferedQos(RosbagOfferedQosYaml({latched}));
  EXPECT_TRUE(q.reliable && q.transient_local);
  const ReplayQos b = ParseOfferedQos(RosbagOfferedQosYaml({OfferedQos{}}));
  EXPECT_FALSE(b.reliable || b.transient_local);
}

// A file written with McapWriter (what the recorder writes) played onto a domain: readers of the
// real types get every sample with its values, keyed samples as their instances, a remapped
// topic under its new name, and rt/clock from the log times.
TEST(Replay, PlaysSamplesBackWithTypesKeysRemapAndClock) {
  namespace fdds = eprosima::fastdds::dds;
  const std::string file = std::string(MAGPIE_BINARY_DIR) + "/tmp_replay_" + std::to_string(getpid()) + ".mcap";
  {
    McapWriter w;
    std::string error;
    ASSERT_TRUE(w.Open(file, {}, &error)) << error;
    const auto* state_schema = msgs::FindSchema("magpie_msgs::msg::dds_::AgentState_");
    const auto* odom_schema = msgs::FindSchema("nav_msgs::msg::dds_::Odometry_");
    ASSERT_TRUE(state_schema && odom_schema);
    OfferedQos reliable;
    reliable.reliable = true;
    const uint16_t state = w.AddChannel(
        "/swarm/agent_state", "cdr", w.AddSchema(state_schema->name, "ros2idl", state_schema->ros2idl),
        {{"offered_qos_profiles", RosbagOfferedQosYaml({OfferedQos{}})}});
    const uint16_t odom = w.AddChannel(
        "/mav1/odometry", "cdr", w.AddSchema(odom_schema->name, "ros2idl", odom_schema->ros2idl),
        {{"offered_qos_profiles", RosbagOfferedQosYaml({reliable})}});
    const uint64_t t0 = 1000000000000ull;
    for (int i = 0; i < 20; ++i) {
      magpie_msgs::msg::AgentState a;
      a.agent_id(i % 2 ? "mav2" : "mav1");
      a.position().x(i);
      const auto bytes = Cdr(a);
      ASSERT_TRUE(w.Write(state, i + 1, t0 + i * 50000000ull, t0, bytes.data(), bytes.size(), &error));
      if (i % 2 == 0) {
        nav_msgs::msg::Odometry o;
        o.header().frame_id("world");
        o.pose().pose().position().x(0.5 * i);
        const auto ob = Cdr(o);
        ASSERT_TRUE(w.Write(odom, i / 2 + 1, t0 + i * 50000000ull, t0, ob.data(), ob.size(), &error));
      }
    }
    ASSERT_TRUE(w.Close(&error)) << error;
  }
  std::string error;
  const int domain = runtime::ReserveLocalDomain(8, &error);
  ASSERT_GE(domain, 0) << error;
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipant* p = factory->create_participant(domain, fdds::PARTICIPANT_QOS_DEFAULT);
  ASSERT_NE(p, nullptr);
  fdds::Subscriber* sub = p->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  auto reader = [&](const std::string& topic, fdds::TopicDataType* type, bool reliable) {
    fdds::TypeSupport support(type);
    support.register_type(p);
    fdds::Topic* t = p->create_topic(topic, support.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    fdds::DataReaderQos q = fdds::DATAREADER_QOS_DEFAULT;
    q.reliability().kind = reliable ? fdds::RELIABLE_RELIABILITY_QOS : fdds::BEST_EFFORT_RELIABILITY_QOS;
    q.history().kind = fdds::KEEP_ALL_HISTORY_QOS;
    return sub->create_datareader(t, q);
  };
  fdds::DataReader* states = reader("rt/swarm/agent_state", new magpie_msgs::msg::AgentStatePubSubType(), false);
  fdds::DataReader* odoms = reader("rt/mav9/odometry", new nav_msgs::msg::OdometryPubSubType(), true);
  fdds::DataReader* clocks = reader("rt/clock", new rosgraph_msgs::msg::ClockPubSubType(), false);
  ASSERT_TRUE(states && odoms && clocks);

  ReplayOptions o;
  o.file = file;
  o.domain_id = domain;
  o.rate = 0.0;
  o.clock = true;
  o.clock_hz = 10.0;
  o.wait_for_readers_s = 20.0;
  ASSERT_TRUE(ParseRemap("/mav1/odometry:=/mav9/odometry", &o.remap, &error));
  auto replayer = Replayer::Create(o, &error);
  ASSERT_TRUE(replayer) << error;
  ASSERT_TRUE(replayer->Run(nullptr, &error)) << error;
  EXPECT_EQ(replayer->stats().published, 30u);
  EXPECT_FALSE(replayer->stats().truncated);
  // Delivered within the process synchronously; reliable ones may still be in flight briefly.
  for (int i = 0; i < 200 && odoms->get_unread_count() < 10; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  fdds::SampleInfo info;
  magpie_msgs::msg::AgentState a;
  std::set<std::string> ids;
  std::set<std::vector<uint8_t>> instances;
  std::map<std::string, double> last_x;  // taken instance by instance: in order within each
  int n = 0;
  while (states->take_next_sample(&a, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    const int x = static_cast<int>(a.position().x());
    EXPECT_EQ(a.agent_id(), x % 2 ? "mav2" : "mav1") << "values intact";
    if (last_x.count(a.agent_id())) {
      EXPECT_EQ(x, last_x[a.agent_id()] + 2) << "in order";
    }
    last_x[a.agent_id()] = x;
    ids.insert(a.agent_id());
    std::vector<uint8_t> key(16);
    for (size_t k = 0; k < 16; ++k) key[k] = info.instance_handle.value[k];
    instances.insert(key);
    ++n;
  }
  EXPECT_EQ(n, 20);
  EXPECT_EQ(ids, (std::set<std::string>{"mav1", "mav2"}));
  EXPECT_EQ(instances.size(), 2u) << "one instance per agent_id: keys from the real type";
  nav_msgs::msg::Odometry od;
  int m = 0;
  while (odoms->take_next_sample(&od, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    EXPECT_EQ(od.header().frame_id(), "world");
    EXPECT_DOUBLE_EQ(od.pose().pose().position().x(), m);
    ++m;
  }
  EXPECT_EQ(m, 10);
  rosgraph_msgs::msg::Clock c;
  int ticks = 0;
  int64_t last = -1;
  while (clocks->take_next_sample(&c, &info) == ReturnCode_t::RETCODE_OK) {
    const int64_t t = static_cast<int64_t>(c.clock().sec()) * 1000000000 + c.clock().nanosec();
    EXPECT_GT(t, last);
    last = t;
    ++ticks;
  }
  EXPECT_EQ(ticks, 10);  // 0.95 s of log time at 10 Hz: t0, t0 + 0.1 s, ..., t0 + 0.9 s
  p->delete_contained_entities();
  factory->delete_participant(p);
  std::remove(file.c_str());
}

}  // namespace
}  // namespace magpie::recording
