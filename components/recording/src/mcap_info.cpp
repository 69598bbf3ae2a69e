#include "magpie/recording/mcap_info.hpp"

#include <algorithm>
#include <cstdio>
#include <map>

#include "magpie/recording/mcap_reader.hpp"

namespace magpie::recording {

bool ReadMcapInfo(const std::string& path, McapFileInfo* info, std::string* error) {
  McapReader reader;
  if (!reader.Open(path, error)) return false;
  McapFileInfo out;
  out.path = path;
  out.profile = reader.profile();
  out.library = reader.library();
  struct Count {
    uint64_t n = 0, bytes = 0, first = 0, last = 0;
  };
  std::map<uint16_t, Count> counts;
  McapMessage m;
  uint64_t first = UINT64_MAX, last = 0;
  while (reader.Next(&m)) {
    Count& c = counts[m.channel_id];
    if (c.n == 0) c.first = m.log_time_ns;
    ++c.n;
    c.bytes += m.data.size();
    c.last = m.log_time_ns;
    first = std::min(first, m.log_time_ns);
    last = std::max(last, m.log_time_ns);
    ++out.messages;
  }
  out.truncated = reader.truncated();
  out.error = reader.error();
  out.duration_s = out.messages > 0 ? 1e-9 * static_cast<double>(last - first) : 0.0;
  for (const auto& [id, ch] : reader.channels()) {
    const Count c = counts.count(id) ? counts.at(id) : Count{};
    McapChannelInfo ci;
    ci.topic = ch.topic;
    const auto schema = reader.schemas().find(ch.schema_id);
    ci.type = schema == reader.schemas().end() ? "(no schema)" : schema->second.name;
    ci.messages = c.n;
    ci.bytes = c.bytes;
    const double span = 1e-9 * static_cast<double>(c.last - c.first);
    ci.rate_hz = c.n > 1 && span > 0 ? static_cast<double>(c.n - 1) / span : 0.0;
    ci.ground_truth = ch.metadata.count("magpie_ground_truth") > 0;
    out.channels.push_back(std::move(ci));
  }
  for (const McapMetadata& md : reader.metadata()) {
    if (md.name != kRecorderMetadataName) continue;
    RecordFileMetadata r;
    std::string e;
    if (FromMetadata(md.metadata, &r, &e)) {
      out.recorder = std::move(r);
      out.recorder_error.clear();
    } else {
      out.recorder.reset();
      out.recorder_error = e;
    }
  }
  *info = std::move(out);
  return true;
}

std::string FormatMcapInfo(const McapFileInfo& info) {
  std::string s;
  char line[512];
  auto add = [&](const char* fmt, auto... args) {
    std::snprintf(line, sizeof(line), fmt, args...);
    s += line;
  };
  add("file:      %s\nprofile:   %s (written by %s)\nduration:  %.3f s\nmessages:  %llu\n",
      info.path.c_str(), info.profile.c_str(), info.library.c_str(), info.duration_s,
      static_cast<unsigned long long>(info.messages));
  if (info.truncated) s += "state:     cut short (no summary): read up to its last complete chunk\n";
  add("%-40s %-40s %9s %9s %11s\n", "topic", "type", "messages", "rate_hz", "bytes");
  for (const McapChannelInfo& c : info.channels) {
    add("%-40s %-40s %9llu %9.2f %11llu%s\n", c.topic.c_str(), c.type.c_str(),
        static_cast<unsigned long long>(c.messages), c.rate_hz,
        static_cast<unsigned long long>(c.bytes), c.ground_truth ? "  (ground truth)" : "");
  }
  if (info.recorder) {
    const RecordFileMetadata& r = *info.recorder;
    add("drops:     %llu while this file was written (%llu since the recording started)",
        static_cast<unsigned long long>(r.dropped),
        static_cast<unsigned long long>(r.dropped_since_start));
    std::string by_topic;
    for (const auto& [topic, n] : r.dropped_by_topic) {
      if (n == 0) continue;
      by_topic += (by_topic.empty() ? "" : ", ") + topic + " " + std::to_string(n);
    }
    s += by_topic.empty() ? "\n" : ": " + by_topic + "\n";
    add("recorder:  file %u of the recording, closed by %s; queue %llu bytes (high water %llu), "
        "drop policy %s\n",
        r.file_index, r.closed_by.c_str(), static_cast<unsigned long long>(r.queue_max_bytes),
        static_cast<unsigned long long>(r.queue_high_water_bytes), r.drop_policy.c_str());
  } else if (!info.recorder_error.empty()) {
    s += "drops:     unknown (" + info.recorder_error + ")\n";
  } else if (info.truncated || !info.error.empty()) {
    s += "drops:     unknown (no magpie_recorder metadata: the file was cut before the recorder "
         "closed it)\n";
  } else {
    s += "drops:     unknown (no magpie_recorder metadata: not closed by magpie's recorder)\n";
  }
  return s;
}

}  // namespace magpie::recording
