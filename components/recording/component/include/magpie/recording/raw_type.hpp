// The pass-through DDS type of the recorder, the replay and the spy: a sample is its serialized
// bytes (CDR, encapsulation header included), copied in and out without knowing the layout.
#pragma once

#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/rtps/common/SerializedPayload.h>

#include <cstring>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "magpie/runtime/guarded_type.hpp"

namespace magpie::recording {

struct RawSample {
  std::vector<uint8_t> data;
  size_t size = 0;  // of the last payload deserialised (also when the bytes are not kept)
};

// Registered under the discovered (or recorded) type's name, and keyed like it, or readers and
// writers of the real type would not match. The key: with `key_type` (the generated type of
// that name, when it is one of ours) the real key of the sample; otherwise a hash of the whole
// sample stands in (each sample its own instance: harmless for a reader that takes everything
// at once, as the recorder's; writers send the key hash with each sample). The key type is
// guarded (magpie/runtime/guarded_type.hpp): a malformed sample gets the stand-in key instead
// of an exception. The pass-through bytes themselves are not checked: the recorder keeps what
// was on the wire, and the spy prints a malformed sample as such.
class RawType final : public eprosima::fastdds::dds::TopicDataType {
 public:
  // keep = false: deserialising records only the size (rate and bandwidth tools: no copy of a
  // 9 MB image just to count it).
  RawType(const std::string& name, bool keyed,
          std::unique_ptr<eprosima::fastdds::dds::TopicDataType> key_type = nullptr, bool keep = true)
      : key_type_(key_type ? std::make_unique<runtime::GuardedType>(std::move(key_type)) : nullptr), keep_(keep) {
    setName(name.c_str());
    m_typeSize = 1u << 16;  // nominal: endpoints use dynamically sized payloads
    m_isGetKeyDefined = keyed;
    auto_fill_type_object(false);
    auto_fill_type_information(false);
  }
  bool serialize(void* data, eprosima::fastrtps::rtps::SerializedPayload_t* payload) override {
    const auto* s = static_cast<RawSample*>(data);
    if (payload->max_size < s->data.size()) payload->reserve(static_cast<uint32_t>(s->data.size()));
    std::memcpy(payload->data, s->data.data(), s->data.size());
    payload->length = static_cast<uint32_t>(s->data.size());
    return true;
  }
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    auto* s = static_cast<RawSample*>(data);
    s->size = payload->length;
    if (keep_) s->data.assign(payload->data, payload->data + payload->length);
    return true;
  }
  std::function<uint32_t()> getSerializedSizeProvider(void* data) override {
    return [data] { return static_cast<uint32_t>(static_cast<RawSample*>(data)->data.size()); };
  }
  void* createData() override { return new RawSample(); }
  void deleteData(void* data) override { delete static_cast<RawSample*>(data); }
  bool getKey(void* data, eprosima::fastrtps::rtps::InstanceHandle_t* handle, bool force_md5) override {
    if (!m_isGetKeyDefined) return false;
    auto* s = static_cast<RawSample*>(data);
    if (key_type_ && key_type_->m_isGetKeyDefined) {
      eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(s->data.size()));
      std::memcpy(payload.data, s->data.data(), s->data.size());
      payload.length = static_cast<uint32_t>(s->data.size());
      void* typed = key_type_->createData();
      const bool ok = key_type_->deserialize(&payload, typed) &&
                      key_type_->getKey(typed, handle, force_md5);
      key_type_->deleteData(typed);
      if (ok) return true;
    }
    uint64_t h = 14695981039346656037ull;
    for (uint8_t b : s->data) h = (h ^ b) * 1099511628211ull;
    for (int i = 0; i < 16; ++i) handle->value[i] = static_cast<uint8_t>(h >> (8 * (i % 8)));
    return true;
  }

 private:
  std::unique_ptr<eprosima::fastdds::dds::TopicDataType> key_type_;
  bool keep_;
};

}  // namespace magpie::recording
