// One websocket client's outgoing frames, between publishers (any thread) and the server thread
// that writes them. Two lanes:
//   - data (Message Data, Time): bounded by a byte limit and a message limit. A frame that does
//     not fit makes room by dropping the oldest queued frame of its own channel first, else the
//     oldest queued frame overall; a frame larger than the byte limit by itself is dropped. So a
//     slow client keeps the newest sample of every channel and a fast channel cannot starve a
//     slow one. Every drop is counted per channel.
//   - control (serverInfo, advertise, unadvertise, status): never dropped, always popped before
//     data; bounded by limits of its own (by default the same two), PushControl refuses (returns
//     false) when full: the client is hopelessly behind and should be disconnected.
// Bytes are frame sizes (the websocket payload: opcode, header, message). Thread-safe: every
// method locks; O(1) per push and pop (amortized).
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <list>
#include <map>
#include <mutex>
#include <string>
#include <unordered_map>

namespace magpie::foxglove {

struct QueuedFrame {
  uint32_t channel = 0;  // data lane: the channel (drop accounting); control lane: 0
  bool binary = true;    // websocket opcode: binary or text
  bool control = false;
  std::string data;  // the websocket message payload
};

class ClientQueue {
 public:
  // Data lane limits; the control lane's are the same unless given (0: same as data).
  ClientQueue(size_t max_bytes, size_t max_messages, size_t control_max_bytes = 0,
              size_t control_max_messages = 0);

  // Queues a data frame, dropping by the policy above. Returns how many frames were dropped by
  // this push (the incoming one included, if it was).
  size_t Push(uint32_t channel, std::string data, bool binary = true);
  // Queues a control frame; false (not queued) when the control lane is full.
  bool PushControl(std::string data, bool binary = false);
  // The next frame: control first, then data in push order. false when both lanes are empty.
  bool Pop(QueuedFrame* out);
  // Discards the queued data frames of `channel` (unsubscribed or removed: not counted as drops).
  // Returns how many.
  size_t DiscardChannel(uint32_t channel);
  void Clear();

  size_t messages() const;  // data lane
  size_t bytes() const;     // data lane
  size_t control_messages() const;
  uint64_t dropped() const;
  std::map<uint32_t, uint64_t> dropped_by_channel() const;
  size_t max_bytes() const { return max_bytes_; }
  size_t max_messages() const { return max_messages_; }

 private:
  using List = std::list<QueuedFrame>;
  void DropOldestLocked(uint32_t channel);  // of `channel` if it has queued frames, else overall

  const size_t max_bytes_;
  const size_t max_messages_;
  const size_t control_max_bytes_;
  const size_t control_max_messages_;
  mutable std::mutex mutex_;
  List data_;                                                            // push order
  std::unordered_map<uint32_t, std::deque<List::iterator>> by_channel_;  // each channel's, in order
  size_t data_bytes_ = 0;
  std::deque<QueuedFrame> control_;
  size_t control_bytes_ = 0;
  uint64_t dropped_ = 0;
  std::map<uint32_t, uint64_t> dropped_by_channel_;
};

}  // namespace magpie::foxglove
