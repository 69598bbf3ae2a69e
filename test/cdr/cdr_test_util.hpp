// Samples for the CDR tests: serialised by our generated types, or written by hand (either
// byte order, aligned as classic CDR).
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>
#include <vector>

#include <fastdds/rtps/common/SerializedPayload.h>
#include <gtest/gtest.h>

namespace magpie::msgs {
template <class T>
struct PubSubTypeOf;  // specialised by every generated <pkg/msg/type.hpp>
}  // namespace magpie::msgs

namespace magpie::cdr {

using Bytes = std::vector<uint8_t>;

// The wire bytes (encapsulation header included) our generated code writes for `msg`.
template <class T>
Bytes Serialize(T& msg) {
  typename magpie::msgs::PubSubTypeOf<T>::type type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&msg)());
  EXPECT_TRUE(type.serialize(&msg, &payload));
  return Bytes(payload.data, payload.data + payload.length);
}

// Hand-made samples, little or big endian, aligned as classic CDR (relative to the end of the
// 4-byte encapsulation header).
class CdrWriter {
 public:
  explicit CdrWriter(bool little) : little_(little) {
    bytes_ = {0x00, static_cast<uint8_t>(little ? 0x01 : 0x00), 0x00, 0x00};
  }
  template <class T>
  CdrWriter& Put(T value) {
    static_assert(std::is_arithmetic_v<T>);
    while ((bytes_.size() - 4) % sizeof(T) != 0) bytes_.push_back(0xee);  // padding
    uint8_t raw[sizeof(T)];
    std::memcpy(raw, &value, sizeof(T));
    for (size_t i = 0; i < sizeof(T); ++i) bytes_.push_back(raw[little_ ? i : sizeof(T) - 1 - i]);
    return *this;
  }
  CdrWriter& String(const std::string& s) {
    Put<uint32_t>(static_cast<uint32_t>(s.size() + 1));
    bytes_.insert(bytes_.end(), s.begin(), s.end());
    bytes_.push_back(0);
    return *this;
  }
  const Bytes& bytes() const { return bytes_; }

 private:
  bool little_;
  Bytes bytes_;
};

}  // namespace magpie::cdr
