// The recorder's hand-off between DDS listener threads (producers) and its writer thread
// (consumer): bounded in bytes, never blocking a producer for longer than an O(1) critical
// section. Drop policy when a sample does not fit: queued *bulk* samples (images, point clouds)
// are dropped oldest first until it does; if it still does not fit, the incoming sample is
// dropped. Every drop is counted per channel. So a slow disk costs images first and never the
// small samples (states, commands) that explain a flight.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace magpie::recording {

// A sample serialised only when the writer thread writes it: the recorder's tap on a container's
// publishers queues the published object itself (shared, no copy) instead of its bytes.
class DeferredPayload {
 public:
  virtual ~DeferredPayload() = default;
  // The bytes it needs at most (the queue's bound counts this).
  virtual size_t size() const = 0;
  // Writes the CDR (encapsulation header included) into `out`, `capacity` (>= size()) zeroed
  // bytes, and sets *length; false if the sample cannot be serialised. Called on the writer
  // thread.
  virtual bool Serialize(uint8_t* out, size_t capacity, size_t* length) const = 0;
};

struct RecordedSample {
  std::string topic;
  uint32_t sequence = 0;         // per topic, from 1, in arrival order
  uint64_t log_time_ns = 0;      // when the recorder received it (system clock)
  uint64_t publish_time_ns = 0;  // the writer's source timestamp
  std::vector<uint8_t> data;     // serialized CDR, encapsulation header included
  std::shared_ptr<const DeferredPayload> deferred;  // or: serialised when written (data empty)
  bool bulk = false;             // dropped first when the queue is full
  size_t bytes() const { return deferred ? deferred->size() : data.size(); }
};

struct RecordQueueStats {
  uint64_t pushed = 0;   // samples accepted (a queued bulk sample dropped later included)
  uint64_t dropped = 0;  // samples dropped: queued bulk ones, and incoming ones that did not fit
  std::map<std::string, uint64_t> dropped_by_topic;
  size_t high_water_bytes = 0;
  size_t queued = 0, queued_bulk = 0;  // samples in the queue now, of which bulk
};

class RecordQueue {
 public:
  explicit RecordQueue(size_t max_bytes) : max_bytes_(max_bytes) {}

  // Queues the sample, or drops by the policy above. Returns false if `s` itself was dropped.
  bool Push(RecordedSample&& s);
  // Waits up to `timeout` for a sample. false: none (timed out, or closed and empty).
  bool Pop(RecordedSample* out, std::chrono::milliseconds timeout);
  // Producers' later pushes are dropped (counted); Pop drains what is queued, then returns false.
  void Close();
  // Closed and empty: Pop will never return a sample again.
  bool Drained() const;
  RecordQueueStats stats() const;
  size_t bytes() const;
  size_t max_bytes() const { return max_bytes_; }

 private:
  void DropLocked(const std::string& topic);
  const size_t max_bytes_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<RecordedSample> queue_;
  size_t bytes_ = 0;
  size_t bulk_ = 0;  // bulk samples queued
  bool closed_ = false;
  RecordQueueStats stats_;
};

}  // namespace magpie::recording
