// The receiving side's guard, around every DDS type the runtime (and the recorder, replay, spy
// and bridge) registers: a sample from the wire reaches our generated code only when its bytes
// pass the type's SampleCheck (magpie/cdr/sample_check.hpp: IDL bounds, key lengths, booleans,
// enums, finite floats), and nothing the generated code throws (Fast CDR's exceptions on a
// malformed or oversized sample, a key too long for Fast DDS's key buffer) leaves it. A sample
// that fails is dropped by Fast DDS like any undeserialisable one and counted here, with the
// reason of the last one.
//
// Counting per reader: deserialisation runs inside DataReader::take on the taking thread, so a
// reader that wants its own counts opens a RejectionScope around its take.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>

#include <fastdds/dds/topic/TopicDataType.hpp>

#include "magpie/runtime/entities.hpp"  // Rejections

namespace magpie::cdr {
class SampleCheck;
}

namespace magpie::runtime {

class GuardedType final : public eprosima::fastdds::dds::TopicDataType {
 public:
  // Wraps `inner` (name, size and key kind copied). The check is the one of inner's DDS type
  // name when it is one of idl/ (compiled once per process and shared), none otherwise.
  explicit GuardedType(std::unique_ptr<eprosima::fastdds::dds::TopicDataType> inner);
  ~GuardedType() override;

  bool serialize(void* data, eprosima::fastrtps::rtps::SerializedPayload_t* payload) override;
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override;
  std::function<uint32_t()> getSerializedSizeProvider(void* data) override;
  void* createData() override;
  void deleteData(void* data) override;
  bool getKey(void* data, eprosima::fastrtps::rtps::InstanceHandle_t* handle, bool force_md5) override;
  bool is_bounded() const override;
  bool is_plain() const override;
  bool construct_sample(void* memory) const override;

  // Rejections outside any RejectionScope (e.g. a key computed on a DDS thread).
  uint64_t unscoped_rejections() const { return unscoped_.load(); }
  // Serialisations and key computations that threw (our own samples: a bug, or a key too long).
  uint64_t local_failures() const { return local_failures_.load(); }
  const cdr::SampleCheck* check() const { return check_.get(); }

  // Whether samples of this DDS type must hold finite floats (every type of idl/ but
  // sensor_msgs/BatteryState, whose unmeasured fields are NaN by ROS convention, and px4_msgs,
  // where NaN means "not set").
  static bool RequiresFiniteFloats(const std::string& dds_type);

 private:
  void Reject(const std::string& reason);

  std::unique_ptr<eprosima::fastdds::dds::TopicDataType> inner_;
  std::shared_ptr<const cdr::SampleCheck> check_;
  std::atomic<uint64_t> unscoped_{0};
  std::atomic<uint64_t> local_failures_{0};
};

// While alive, rejections by any GuardedType on this thread are counted into `into`.
class RejectionScope {
 public:
  explicit RejectionScope(Rejections* into);
  ~RejectionScope();
  RejectionScope(const RejectionScope&) = delete;
  RejectionScope& operator=(const RejectionScope&) = delete;

 private:
  Rejections* previous_;
};

}  // namespace magpie::runtime
