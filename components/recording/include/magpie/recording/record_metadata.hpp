// What the recorder stores in each file about the recording: the MCAP Metadata record named
// "magpie_recorder", written when the file is closed (at the end of the recording or when a
// split rotates to the next file). Keys and units: docs/recording.md ("Drops in the file").
// A file without it was cut before it was closed (or not written by magpie's recorder): its
// drops are unknown. Plain C++.
#pragma once

#include <cstdint>
#include <map>
#include <string>

namespace magpie::recording {

inline constexpr const char* kRecorderMetadataName = "magpie_recorder";
// The queue's drop policy (RecordQueue), as the metadata names it.
inline constexpr const char* kDropPolicy = "bulk_oldest_first_then_incoming";

struct RecordFileMetadata {
  uint32_t file_index = 0;           // this file's place in the recording (split files 0, 1, ...)
  std::string closed_by;             // "stop" (end of the recording) or "split" (rotation)
  uint64_t written = 0;              // messages in this file
  uint64_t dropped = 0;              // samples dropped while this file was the one written
  uint64_t dropped_since_start = 0;  // dropped from the start of the recording to this close
  // By channel topic (the file's topic names, "/mav1/odometry"); every topic with a message
  // written or dropped in this file's time has both entries.
  std::map<std::string, uint64_t> written_by_topic;
  std::map<std::string, uint64_t> dropped_by_topic;
  uint64_t queue_max_bytes = 0;         // the hand-off queue's bound [bytes]
  uint64_t queue_high_water_bytes = 0;  // the most it held, from the start [bytes]
  std::string drop_policy = kDropPolicy;
  std::string bulk_types;               // comma-separated DDS type names dropped first
};

// The record's key/value strings (version "1").
std::map<std::string, std::string> ToMetadata(const RecordFileMetadata& m);

// Parses them back. False with *error naming the key and what was expected ("magpie_recorder
// metadata: key 'dropped': expected a non-negative integer, got 'x'") on a missing key, a bad
// number, an unknown version or per-topic counts that do not add up to the totals.
bool FromMetadata(const std::map<std::string, std::string>& metadata, RecordFileMetadata* out,
                  std::string* error);

}  // namespace magpie::recording
