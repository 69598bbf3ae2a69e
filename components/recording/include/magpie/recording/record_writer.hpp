// The recorder's writer side: one thread that takes samples from a RecordQueue and writes them
// to MCAP (McapWriter), one channel per topic, closing a chunk at least every flush period,
// rotating files by size or duration, and closing each file with the "magpie_recorder" Metadata
// record (record_metadata.hpp: what was written and dropped meanwhile). Plain C++: the DDS side
// (Recorder) only fills the queue and says what a topic is (DescribeTopic).
//
// The queue's producers never wait for the disk: a slow or stalled sink only makes the queue
// fill up, and the queue then drops by its policy (bulk first) and counts. The sink is
// injectable (RecordWriterOptions::open_sink), so a test can stall the disk at will.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "magpie/recording/mcap_writer.hpp"
#include "magpie/recording/record_queue.hpp"

namespace magpie::recording {

// How a topic is recorded: its channel and schema (looked up once per file, on its first sample).
struct ChannelDescription {
  std::string channel_topic;  // the channel's name in the file ("/mav1/odometry")
  std::string type;           // DDS type name (statistics only)
  std::string schema_name;    // "" : no schema (schema id 0)
  std::string schema_encoding;
  std::string schema_data;
  std::map<std::string, std::string> metadata;  // channel metadata (offered_qos_profiles, ...)
};
// Called on the writer thread with a queued sample's topic (also for a topic whose samples were
// all dropped, for the drop counts' names). Must be thread-safe with respect to the caller's
// own threads.
using DescribeTopic = std::function<ChannelDescription(const std::string& topic)>;

struct RecordWriterOptions {
  std::string output = "magpie.mcap";  // the file, or the stem of split files <stem>_<n>.mcap
  McapWriterOptions::Compression compression = McapWriterOptions::Compression::kZstd;
  bool crc = true;
  uint64_t chunk_bytes = 4 << 20;      // uncompressed bytes per chunk (0: a chunk per message)
  double flush_period_s = 1.0;         // a chunk is closed at least this often (steady clock)
  uint64_t split_bytes = 0;            // > 0: a new file once this many bytes are written
  double split_duration_s = 0.0;       // > 0: a new file after this long in log time
  // Opens the sink of each file; empty: OpenFileSink (the file itself).
  std::function<std::unique_ptr<McapSink>(const std::string& path, std::string* error)> open_sink;
};

struct RecordWriterStats {
  uint64_t written = 0;                      // messages written, every file
  uint64_t discarded = 0;                    // taken from the queue after a write failure
  uint64_t unserialisable = 0;               // deferred samples whose serialisation failed
  uint64_t bytes = 0;                        // handed to the sinks, every file
  std::vector<std::string> files;
  std::map<std::string, uint64_t> written_by_topic;  // by queue topic (DDS name)
  std::map<std::string, std::string> type_by_topic;
};

class RecordWriter {
 public:
  // `queue` must outlive the writer. `describe` is required.
  RecordWriter(RecordQueue* queue, RecordWriterOptions options, DescribeTopic describe);
  ~RecordWriter();  // Stop()
  RecordWriter(const RecordWriter&) = delete;
  RecordWriter& operator=(const RecordWriter&) = delete;

  // Opens the first file (here, so a bad path fails at once) and starts the writer thread.
  bool Start(std::string* error);
  // Closes the queue (later pushes are dropped, counted), writes what it holds, closes the file
  // with its metadata and summary, joins the thread. False with *error if a write failed
  // (the first failure). Idempotent.
  bool Stop(std::string* error = nullptr);
  RecordWriterStats stats() const;

 private:
  bool OpenNext(std::string* error);
  bool CloseCurrent(const char* closed_by, std::string* error);
  bool Write(const RecordedSample& s, std::string* error);
  void Loop();
  std::string PathOf(size_t index) const;

  RecordQueue* queue_;
  const RecordWriterOptions options_;
  const DescribeTopic describe_;
  std::thread thread_;
  bool started_ = false;

  // Writer thread's (and Start()'s before the thread exists).
  std::unique_ptr<McapWriter> writer_;
  std::map<std::string, uint16_t> channels_;        // topic -> channel id, in the current file
  std::map<std::string, std::string> channel_topic_;  // topic -> channel topic name
  std::map<std::string, uint64_t> file_written_;    // this file's, by topic
  std::map<std::string, uint64_t> drops_at_open_;   // the queue's drop counts when it opened
  uint64_t file_start_ns_ = 0;   // log time of the current file's first message
  bool file_started_ = false;
  std::string write_error_;

  mutable std::mutex mutex_;  // stats_
  RecordWriterStats stats_;
  uint64_t bytes_done_ = 0;   // of closed files
};

}  // namespace magpie::recording
