#include "magpie/recording/record_queue.hpp"

#include <algorithm>

namespace magpie::recording {

void RecordQueue::DropLocked(const std::string& topic) {
  ++stats_.dropped;
  ++stats_.dropped_by_topic[topic];
}

bool RecordQueue::Push(RecordedSample&& s) {
  const size_t size = s.bytes();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (closed_) {
      DropLocked(s.topic);
      return false;
    }
    // Make room by dropping queued bulk samples, oldest first.
    for (auto it = queue_.begin(); bytes_ + size > max_bytes_ && it != queue_.end();) {
      if (!it->bulk) {
        ++it;
        continue;
      }
      bytes_ -= it->bytes();
      --bulk_;
      DropLocked(it->topic);
      it = queue_.erase(it);
    }
    if (bytes_ + size > max_bytes_) {
      DropLocked(s.topic);
      return false;
    }
    bytes_ += size;
    bulk_ += s.bulk ? 1 : 0;
    stats_.high_water_bytes = std::max(stats_.high_water_bytes, bytes_);
    ++stats_.pushed;
    queue_.push_back(std::move(s));
  }
  cv_.notify_one();
  return true;
}

bool RecordQueue::Pop(RecordedSample* out, std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (!cv_.wait_for(lock, timeout, [this] { return !queue_.empty() || closed_; })) return false;
  if (queue_.empty()) return false;
  *out = std::move(queue_.front());
  queue_.pop_front();
  bytes_ -= out->bytes();
  bulk_ -= out->bulk ? 1 : 0;
  return true;
}

void RecordQueue::Close() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
  }
  cv_.notify_all();
}

bool RecordQueue::Drained() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return closed_ && queue_.empty();
}

RecordQueueStats RecordQueue::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  RecordQueueStats s = stats_;
  s.queued = queue_.size();
  s.queued_bulk = bulk_;
  return s;
}

size_t RecordQueue::bytes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return bytes_;
}

}  // namespace magpie::recording
