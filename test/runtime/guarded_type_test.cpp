// GuardedType: the receiving side's guard around every registered type. Unit level (keys too long
// for Fast DDS's key buffer, malformed payloads, counting scopes) and the runtime path: a hostile
// writer's samples on a team topic are dropped and counted per topic while good ones arrive.
#include "magpie/runtime/guarded_type.hpp"

#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <thread>
#include <vector>

#include "magpie/runtime/context.hpp"
#include "magpie/runtime/entities.hpp"
#include "magpie/runtime/executor.hpp"
#include "../cdr/cdr_test_util.hpp"
#include "magpie_msgs/msg/agent_state.hpp"
#include "magpie_msgs/msg/object_tracks.hpp"
#include "test_util.hpp"

namespace magpie::runtime {
namespace {

namespace dds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;
using cdr::Bytes;
using cdr::Serialize;  // the CDR tests' helper: the wire bytes our generated code writes

bool Deserialize(dds::TopicDataType& type, const Bytes& bytes, void* data) {
  rtps::SerializedPayload_t payload(static_cast<uint32_t>(bytes.size()));
  std::memcpy(payload.data, bytes.data(), bytes.size());
  payload.length = static_cast<uint32_t>(bytes.size());
  return type.deserialize(&payload, data);
}

TEST(GuardedType, AKeyTooLongForFastDdsIsRefusedNotThrown) {
  magpie_msgs::msg::AgentState s;
  s.agent_id(std::string(400, 'x'));
  rtps::InstanceHandle_t handle;
  magpie_msgs::msg::AgentStatePubSubType bare;
  EXPECT_ANY_THROW(bare.getKey(&s, &handle, false)) << "the generated code throws (negative control)";
  GuardedType guarded(std::make_unique<magpie_msgs::msg::AgentStatePubSubType>());
  EXPECT_FALSE(guarded.getKey(&s, &handle, false));
  EXPECT_EQ(guarded.local_failures(), 1u);
  s.agent_id("mav1");
  EXPECT_TRUE(guarded.getKey(&s, &handle, false));
  EXPECT_EQ(std::string(guarded.getName()), std::string(bare.getName()));
  EXPECT_TRUE(guarded.m_isGetKeyDefined);
}

TEST(GuardedType, MalformedSamplesAreRefusedAndCountedInTheTakingThreadsScope) {
  GuardedType guarded(std::make_unique<magpie_msgs::msg::ObjectTracksPubSubType>());
  ASSERT_NE(guarded.check(), nullptr);
  magpie_msgs::msg::ObjectTracks m;
  m.tracks().resize(3);
  magpie_msgs::msg::ObjectTracks out;
  Rejections r;
  {
    RejectionScope scope(&r);
    EXPECT_TRUE(Deserialize(guarded, Serialize(m), &out));
    EXPECT_EQ(out.tracks().size(), 3u);
    m.tracks().resize(100000);
    EXPECT_FALSE(Deserialize(guarded, Serialize(m), &out));
    Bytes cut = Serialize(m);
    cut.resize(9);
    EXPECT_FALSE(Deserialize(guarded, cut, &out));
  }
  EXPECT_EQ(r.malformed, 2u);
  EXPECT_NE(r.last_reason.find("is cut"), std::string::npos) << r.last_reason;
  m.tracks().resize(1);
  m.tracks()[0].velocity().x(std::numeric_limits<double>::quiet_NaN());
  EXPECT_FALSE(Deserialize(guarded, Serialize(m), &out)) << "outside any scope";
  EXPECT_EQ(guarded.unscoped_rejections(), 1u);
  EXPECT_EQ(r.malformed, 2u);
}

TEST(GuardedType, NonFiniteFloatsAreAllowedOnlyWhereTheTypeUsesThem) {
  EXPECT_TRUE(GuardedType::RequiresFiniteFloats("nav_msgs::msg::dds_::Odometry_"));
  EXPECT_TRUE(GuardedType::RequiresFiniteFloats("magpie_msgs::msg::dds_::AgentState_"));
  EXPECT_FALSE(GuardedType::RequiresFiniteFloats("sensor_msgs::msg::dds_::BatteryState_"));
  EXPECT_FALSE(GuardedType::RequiresFiniteFloats("px4_msgs::msg::dds_::VehicleAttitudeSetpoint_"));
}

// A writer that sends whatever bytes it is given, keyed with one fixed instance: what a
// participant that is not ours (or a faulty one) can put on a team topic.
class BytesType final : public dds::TopicDataType {
 public:
  explicit BytesType(const char* name) {
    setName(name);
    m_typeSize = 1u << 20;
    m_isGetKeyDefined = true;
    auto_fill_type_object(false);
    auto_fill_type_information(false);
  }
  bool serialize(void* data, rtps::SerializedPayload_t* payload) override {
    const auto* b = static_cast<Bytes*>(data);
    if (payload->max_size < b->size()) payload->reserve(static_cast<uint32_t>(b->size()));
    std::memcpy(payload->data, b->data(), b->size());
    payload->length = static_cast<uint32_t>(b->size());
    return true;
  }
  bool deserialize(rtps::SerializedPayload_t*, void*) override { return false; }
  std::function<uint32_t()> getSerializedSizeProvider(void* data) override {
    return [data] { return static_cast<uint32_t>(static_cast<Bytes*>(data)->size()); };
  }
  void* createData() override { return new Bytes(); }
  void deleteData(void* data) override { delete static_cast<Bytes*>(data); }
  bool getKey(void*, rtps::InstanceHandle_t* handle, bool) override {
    for (int i = 0; i < 16; ++i) handle->value[i] = static_cast<uint8_t>(i + 1);
    return true;
  }
};

TEST(GuardedType, AHostileWritersSamplesAreDroppedAndCountedPerTopicGoodOnesArrive) {
  std::string error;
  SimClock clock;
  Executor executor{clock};
  const int domain = testing::UniqueDomain(9);
  auto hostile = Context::Create({"intruder", domain, testing::QosFile(), "magpie_participant_inprocess"},
                                 executor, &error);
  ASSERT_TRUE(hostile) << error;
  auto receiver = Context::Create({"mav1", domain, testing::QosFile(), "magpie_participant_inprocess"},
                                  executor, &error);
  ASSERT_TRUE(receiver) << error;
  std::vector<std::string> ids;
  Subscription<magpie_msgs::msg::AgentState> sub(
      *receiver, "rt/swarm/agent_state", "state", nullptr,
      [&](const magpie_msgs::msg::AgentState& s, const MessageInfo&) { ids.push_back(s.agent_id()); });

  dds::TypeSupport type(new BytesType("magpie_msgs::msg::dds_::AgentState_"));
  ASSERT_EQ(type.register_type(hostile->participant()), ReturnCode_t::RETCODE_OK);
  dds::Topic* topic = hostile->participant()->create_topic("rt/swarm/agent_state", type.get_type_name(),
                                                           dds::TOPIC_QOS_DEFAULT);
  ASSERT_NE(topic, nullptr);
  dds::DataWriterQos wq;
  ASSERT_EQ(hostile->dds_publisher()->get_datawriter_qos_from_profile("state", wq), ReturnCode_t::RETCODE_OK);
  wq.history().depth = 100;
  dds::DataWriter* writer = hostile->dds_publisher()->create_datawriter(topic, wq);
  ASSERT_NE(writer, nullptr);
  // Both sides: a writer delivers only to readers it has matched itself.
  const auto writer_matched = [writer] {
    dds::PublicationMatchedStatus status;
    writer->get_publication_matched_status(status);
    return status.current_count;
  };
  for (int i = 0; i < 500 && (sub.matched_writers() == 0 || writer_matched() == 0); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_EQ(sub.matched_writers(), 1);
  ASSERT_EQ(writer_matched(), 1);

  magpie_msgs::msg::AgentState good;
  good.agent_id("mav2");
  magpie_msgs::msg::AgentState long_id;
  long_id.agent_id(std::string(400, 'm'));
  magpie_msgs::msg::AgentState nan_position;
  nan_position.agent_id("mav3");
  nan_position.position().z(std::numeric_limits<double>::quiet_NaN());
  Bytes garbage = Serialize(good);
  garbage.resize(7);
  std::vector<Bytes> samples = {Serialize(good), Serialize(long_id), Serialize(nan_position), garbage,
                                Serialize(good)};
  std::vector<std::string> reasons;
  for (Bytes& b : samples) {
    const uint64_t before = sub.rejections().malformed;
    ASSERT_TRUE(writer->write(&b));
    // One sample at a time: the topic keeps one per instance (keep-last 1).
    executor.SpinLockstep(clock, clock.NowNs() + 10'000'000);
    if (sub.rejections().malformed != before) reasons.push_back(sub.rejections().last_reason);
  }
  EXPECT_EQ(ids, (std::vector<std::string>{"mav2", "mav2"}));
  EXPECT_EQ(sub.rejections().malformed, 3u);
  ASSERT_EQ(reasons.size(), 3u);
  EXPECT_EQ(reasons[0], "field agent_id (a key) has 400 characters, more than the 255 a key may hold");
  EXPECT_EQ(reasons[1], "field position.z is nan");
  ASSERT_EQ(receiver->rejected().count("rt/swarm/agent_state"), 1u);
  EXPECT_EQ(receiver->rejected().at("rt/swarm/agent_state").malformed, 3u);
  EXPECT_EQ(receiver->rejected_total(), 3u);
  EXPECT_NE(sub.rejections().last_reason.find("is cut"), std::string::npos) << sub.rejections().last_reason;
  hostile->dds_publisher()->delete_datawriter(writer);
  hostile->participant()->delete_topic(topic);
}

}  // namespace
}  // namespace magpie::runtime
