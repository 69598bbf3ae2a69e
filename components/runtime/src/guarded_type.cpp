#include "magpie/runtime/guarded_type.hpp"

#include <exception>
#include <map>
#include <stdexcept>

#include "magpie/cdr/sample_check.hpp"
#include "magpie/msgs/schemas.hpp"

namespace magpie::runtime {

namespace dds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;

namespace {

thread_local Rejections* t_scope = nullptr;

// One compiled check per DDS type name and process (types are registered once per participant
// and every participant shares it). nullptr: not one of idl/.
std::shared_ptr<const cdr::SampleCheck> CheckFor(const std::string& dds_type) {
  static std::mutex mutex;
  static std::map<std::string, std::shared_ptr<const cdr::SampleCheck>> cache;
  std::lock_guard<std::mutex> lock(mutex);
  auto it = cache.find(dds_type);
  if (it != cache.end()) return it->second;
  std::shared_ptr<const cdr::SampleCheck> check;
  if (const auto* schema = msgs::FindSchema(dds_type)) {
    cdr::IdlTypes types;
    std::string error;
    auto compiled = std::make_shared<cdr::SampleCheck>();
    cdr::CheckOptions options;
    options.finite_floats = GuardedType::RequiresFiniteFloats(dds_type);
    // The schemas are generated from idl/ and parsed by a test of every type: a failure here is
    // a build defect, never a runtime condition.
    if (!types.Parse(schema->ros2idl, &error) || !compiled->Compile(types, schema->name, options, &error)) {
      throw std::logic_error("the schema of " + dds_type + " does not compile: " + error);
    }
    check = std::move(compiled);
  }
  cache.emplace(dds_type, check);
  return check;
}

}  // namespace

bool GuardedType::RequiresFiniteFloats(const std::string& dds_type) {
  return dds_type.rfind("px4_msgs::", 0) != 0 && dds_type != "sensor_msgs::msg::dds_::BatteryState_";
}

GuardedType::GuardedType(std::unique_ptr<dds::TopicDataType> inner)
    : inner_(std::move(inner)), check_(CheckFor(inner_->getName())) {
  setName(inner_->getName());
  m_typeSize = inner_->m_typeSize;
  m_isGetKeyDefined = inner_->m_isGetKeyDefined;
  auto_fill_type_object(false);
  auto_fill_type_information(false);
}

GuardedType::~GuardedType() = default;

void GuardedType::Reject(const std::string& reason) {
  if (t_scope != nullptr) {
    ++t_scope->malformed;
    t_scope->last_reason = reason;
  } else {
    unscoped_.fetch_add(1);
  }
}

bool GuardedType::serialize(void* data, rtps::SerializedPayload_t* payload) {
  try {
    return inner_->serialize(data, payload);
  } catch (...) {
    local_failures_.fetch_add(1);
    return false;
  }
}

bool GuardedType::deserialize(rtps::SerializedPayload_t* payload, void* data) {
  if (check_) {
    if (t_scope != nullptr) {
      std::string why;
      if (!check_->Check(payload->data, payload->length, &why)) {
        Reject(why);
        return false;
      }
    } else if (!check_->Check(payload->data, payload->length, nullptr)) {
      Reject(std::string());
      return false;
    }
  }
  try {
    if (inner_->deserialize(payload, data)) return true;
    Reject("cannot deserialise a sample of " + std::to_string(payload->length) + " bytes");
  } catch (const std::exception& e) {
    Reject(std::string("cannot deserialise: ") + e.what());
  } catch (...) {
    Reject("cannot deserialise: unknown exception");
  }
  return false;
}

std::function<uint32_t()> GuardedType::getSerializedSizeProvider(void* data) {
  return inner_->getSerializedSizeProvider(data);
}

void* GuardedType::createData() { return inner_->createData(); }

void GuardedType::deleteData(void* data) { inner_->deleteData(data); }

bool GuardedType::getKey(void* data, rtps::InstanceHandle_t* handle, bool force_md5) {
  try {
    return inner_->getKey(data, handle, force_md5);
  } catch (...) {
    // A key longer than Fast DDS's key buffer: our own sample (write() then fails), or one a
    // reader deserialised to compute its key (Fast DDS then drops it).
    local_failures_.fetch_add(1);
    return false;
  }
}

bool GuardedType::is_bounded() const { return inner_->is_bounded(); }
bool GuardedType::is_plain() const { return inner_->is_plain(); }
bool GuardedType::construct_sample(void* memory) const { return inner_->construct_sample(memory); }

RejectionScope::RejectionScope(Rejections* into) : previous_(t_scope) { t_scope = into; }
RejectionScope::~RejectionScope() { t_scope = previous_; }

}  // namespace magpie::runtime
