// What `magpie_record info FILE.mcap` shows (like `ros2 bag info`): one streaming pass over the
// data section (McapReader), so a file cut short reads as far as it goes. Plain C++.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "magpie/recording/record_metadata.hpp"

namespace magpie::recording {

struct McapChannelInfo {
  std::string topic;
  std::string type;          // schema name, "(no schema)" without one
  uint64_t messages = 0;
  uint64_t bytes = 0;        // message payloads
  double rate_hz = 0.0;      // (messages - 1) over the span of their log times
  bool ground_truth = false;  // channel metadata magpie_ground_truth
};

struct McapFileInfo {
  std::string path, profile, library;
  bool truncated = false;    // cut short: no DataEnd, no summary
  std::string error;         // the file is corrupt from here on (what was read is above)
  double duration_s = 0.0;   // first to last log time
  uint64_t messages = 0;
  std::vector<McapChannelInfo> channels;  // by channel id
  // The recorder's "magpie_recorder" metadata (written when it closed the file), if there.
  std::optional<RecordFileMetadata> recorder;
  std::string recorder_error;  // present but malformed: why
};

// False with *error only when the file cannot be opened or is not MCAP; corruption later on is
// reported in info->error.
bool ReadMcapInfo(const std::string& path, McapFileInfo* info, std::string* error);

// The text `magpie_record info` prints, ending with the drops line: the drop counts from the
// recorder's metadata, or "drops: unknown (...)" saying why they are not known.
std::string FormatMcapInfo(const McapFileInfo& info);

}  // namespace magpie::recording
