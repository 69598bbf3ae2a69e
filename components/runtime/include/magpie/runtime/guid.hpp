// Fast DDS GUIDs as plain bytes, for maps and comparisons across participants: the 12-byte
// participant prefix and the 16-byte endpoint GUID (prefix, then entity id). Includes a Fast DDS
// header: for .cpp files that already talk to Fast DDS, not for widely included headers.
#pragma once

#include <fastdds/rtps/common/Guid.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <iterator>

namespace magpie::runtime {

inline std::array<uint8_t, 12> PrefixBytes(const eprosima::fastrtps::rtps::GuidPrefix_t& p) {
  std::array<uint8_t, 12> b{};
  std::copy(std::begin(p.value), std::end(p.value), b.begin());
  return b;
}

inline std::array<uint8_t, 16> GuidBytes(const eprosima::fastrtps::rtps::GUID_t& g) {
  std::array<uint8_t, 16> b{};
  std::copy(std::begin(g.guidPrefix.value), std::end(g.guidPrefix.value), b.begin());
  std::copy(std::begin(g.entityId.value), std::end(g.entityId.value), b.begin() + 12);
  return b;
}

}  // namespace magpie::runtime
