// The recorder: joins a DDS domain as its own participant, subscribes to every selected topic
// it discovers with a pass-through type (the exact CDR bytes from the wire, no deserialisation,
// any type, ours or not), and writes them to MCAP on its own thread (docs/recording.md).
//
// DDS listener threads only copy the bytes into a bounded queue (RecordQueue: images dropped
// first when it is full, every drop counted) and never wait for the disk; the writer thread
// (RecordWriter, the pure library's) owns the file and closes each file with the drop counts.
//
// Loaded into a MAV's container (RecorderComponent) it also taps the container's publishers
// (RecorderOptions::tap_context, runtime::PublicationTap): what they publish on volatile topics
// reaches the queue as the published object itself, shared, and is serialised once, on the
// writer thread, into the file. No DDS write is made for it, no copy is queued, and a topic no
// reader outside the container wants (a camera) never goes on DDS at all. Those writers get no
// DDS reader; on a topic that also has other writers (the team's rt/swarm/...), the DDS reader
// skips the tapped writers' samples, so each sample is in the file once.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "magpie/runtime/security.hpp"

namespace magpie::runtime {
class Context;
}
#include "magpie/recording/record_queue.hpp"
#include "magpie/recording/selection.hpp"

namespace magpie::recording {

struct RecorderOptions {
  std::string output = "magpie.mcap";   // file, or the stem of split files (<stem>_<n>.mcap)
  int domain_id = 0;
  std::string qos_file;                 // magpie's QoS XML (its participant profile), or empty
  std::string participant_profile = "magpie_participant";
  runtime::SecurityOptions security;    // a secure team: keystore and enclave (docs/security.md)
  TopicSelection topics;
  std::string compression = "zstd";     // zstd | lz4 | none
  bool crc = true;                      // CRC-32 of every chunk (about 1 GB/s of one core)
  uint64_t chunk_bytes = 4 << 20;       // uncompressed bytes per chunk
  double flush_period_s = 1.0;          // a chunk is closed at least this often: a power cut
                                        // loses at most this much
  uint64_t queue_bytes = 256ull << 20;  // the hand-off queue's bound
  uint64_t split_bytes = 0;             // > 0: a new file once this many bytes are written
  double split_duration_s = 0.0;        // > 0: a new file after this long (log time)
  // The log time of a sample [ns]: empty: the system clock (ns since the Unix epoch); the
  // component gives its container's clock (simulated time under clock: sim). Called on DDS
  // listener threads: must be thread-safe.
  std::function<uint64_t()> log_clock;
  // Non-null: the publishers of this context (and with tap_group, of its intra group) hand the
  // samples they publish on selected volatile topics to the recorder directly (see above): any
  // selected topic of that context's own publishers, and the topics in this recorder's agent
  // namespace (rt/<agent>/...) of the group's. Must outlive Stop().
  runtime::Context* tap_context = nullptr;
  bool tap_group = false;
};

struct TopicStats {
  std::string type;
  uint64_t recorded = 0;
  uint64_t dropped = 0;
};

struct RecorderStats {
  uint64_t recorded = 0, dropped = 0, bytes = 0;
  uint64_t discarded = 0;  // taken from the queue after a write failure (in no file)
  uint64_t tapped = 0;     // samples taken from the container's publishers (no DDS)
  uint64_t unserialisable = 0;  // tapped samples whose serialisation failed (in no file)
  std::vector<std::string> files;
  std::map<std::string, TopicStats> topics;
};

class Recorder {
 public:
  // Validates the options; false with `error` naming the option.
  static std::unique_ptr<Recorder> Create(const RecorderOptions& options, std::string* error);
  ~Recorder();  // Stop()
  // Creates the participant and starts the threads; the first file is opened here.
  bool Start(std::string* error);
  // Stops discovery and the readers, drains the queue and closes the file (summary written).
  // Returns false with `error` if the file could not be written completely.
  bool Stop(std::string* error = nullptr);
  RecorderStats stats() const;
  // Topics subscribed so far (thread-safe).
  size_t subscribed() const;
  // Waits up to `timeout_s` until every topic of `topics` (DDS names) has a reader matched with
  // at least one writer, so the recording holds them from their next sample on. False with
  // *missing naming those that are not (yet) matched.
  bool WaitForTopics(const std::vector<std::string>& topics, double timeout_s,
                     std::string* missing) const;
  // Writers the DDS reader of `topic` has matched (0: no reader); tapped writers it skips count
  // too once matched. Thread-safe.
  int matched_writers(const std::string& topic) const;

 private:
  explicit Recorder(const RecorderOptions& options);
  class Impl;
  RecorderOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace magpie::recording
