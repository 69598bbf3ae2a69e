#include "magpie/recording/record_metadata.hpp"

#include <cerrno>
#include <cstdlib>

namespace magpie::recording {
namespace {

constexpr const char* kWrittenPrefix = "written:";
constexpr const char* kDroppedPrefix = "dropped:";

bool StartsWith(const std::string& s, const char* prefix) {
  return s.compare(0, std::char_traits<char>::length(prefix), prefix) == 0;
}

}  // namespace

std::map<std::string, std::string> ToMetadata(const RecordFileMetadata& m) {
  std::map<std::string, std::string> out = {
      {"version", "1"},
      {"file_index", std::to_string(m.file_index)},
      {"closed_by", m.closed_by},
      {"written", std::to_string(m.written)},
      {"dropped", std::to_string(m.dropped)},
      {"dropped_since_start", std::to_string(m.dropped_since_start)},
      {"queue_max_bytes", std::to_string(m.queue_max_bytes)},
      {"queue_high_water_bytes", std::to_string(m.queue_high_water_bytes)},
      {"drop_policy", m.drop_policy},
      {"bulk_types", m.bulk_types},
  };
  for (const auto& [topic, n] : m.written_by_topic) {
    out[kWrittenPrefix + topic] = std::to_string(n);
    out.emplace(kDroppedPrefix + topic, "0");
  }
  for (const auto& [topic, n] : m.dropped_by_topic) {
    out[kDroppedPrefix + topic] = std::to_string(n);
    out.emplace(kWrittenPrefix + topic, "0");
  }
  return out;
}

bool FromMetadata(const std::map<std::string, std::string>& metadata, RecordFileMetadata* out,
                  std::string* error) {
  const std::string what = std::string(kRecorderMetadataName) + " metadata: ";
  auto fail = [&](const std::string& message) {
    if (error != nullptr) *error = what + message;
    return false;
  };
  auto number = [&](const std::string& key, const std::string& text, uint64_t* v) {
    errno = 0;
    char* end = nullptr;
    const unsigned long long n = std::strtoull(text.c_str(), &end, 10);
    if (text.empty() || text[0] < '0' || text[0] > '9' || *end != '\0' || errno == ERANGE) {
      return fail("key '" + key + "': expected a non-negative integer, got '" + text + "'");
    }
    *v = n;
    return true;
  };
  auto required = [&](const char* key, std::string* v) {
    const auto it = metadata.find(key);
    if (it == metadata.end()) return fail(std::string("key '") + key + "' missing");
    *v = it->second;
    return true;
  };
  auto required_number = [&](const char* key, uint64_t* v) {
    std::string text;
    return required(key, &text) && number(key, text, v);
  };
  RecordFileMetadata m;
  std::string version;
  if (!required("version", &version)) return false;
  if (version != "1") return fail("key 'version': expected 1, got '" + version + "'");
  uint64_t index = 0;
  if (!required_number("file_index", &index)) return false;
  if (index > UINT32_MAX) return fail("key 'file_index': expected at most 4294967295");
  m.file_index = static_cast<uint32_t>(index);
  if (!required("closed_by", &m.closed_by)) return false;
  if (m.closed_by != "stop" && m.closed_by != "split") {
    return fail("key 'closed_by': expected stop or split, got '" + m.closed_by + "'");
  }
  if (!required_number("written", &m.written) || !required_number("dropped", &m.dropped) ||
      !required_number("dropped_since_start", &m.dropped_since_start) ||
      !required_number("queue_max_bytes", &m.queue_max_bytes) ||
      !required_number("queue_high_water_bytes", &m.queue_high_water_bytes) ||
      !required("drop_policy", &m.drop_policy) || !required("bulk_types", &m.bulk_types)) {
    return false;
  }
  uint64_t written_sum = 0, dropped_sum = 0;
  for (const auto& [key, value] : metadata) {
    const bool written = StartsWith(key, kWrittenPrefix);
    const bool dropped = StartsWith(key, kDroppedPrefix);
    if (!written && !dropped) continue;  // the fixed keys above, or a later version's
    uint64_t n = 0;
    if (!number(key, value, &n)) return false;
    const std::string topic = key.substr(written ? std::char_traits<char>::length(kWrittenPrefix)
                                                 : std::char_traits<char>::length(kDroppedPrefix));
    (written ? m.written_by_topic : m.dropped_by_topic)[topic] = n;
    (written ? written_sum : dropped_sum) += n;
  }
  if (written_sum != m.written) {
    return fail("keys 'written:<topic>': expected them to add up to 'written' (" +
                std::to_string(m.written) + "), got " + std::to_string(written_sum));
  }
  if (dropped_sum != m.dropped) {
    return fail("keys 'dropped:<topic>': expected them to add up to 'dropped' (" +
                std::to_string(m.dropped) + "), got " + std::to_string(dropped_sum));
  }
  if (m.dropped_since_start < m.dropped) {
    return fail("key 'dropped_since_start': expected at least 'dropped' (" +
                std::to_string(m.dropped) + "), got " + std::to_string(m.dropped_since_start));
  }
  *out = std::move(m);
  return true;
}

}  // namespace magpie::recording
