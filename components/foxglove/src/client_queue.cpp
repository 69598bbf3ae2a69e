#include "magpie/foxglove/client_queue.hpp"

#include <utility>

namespace magpie::foxglove {

ClientQueue::ClientQueue(size_t max_bytes, size_t max_messages, size_t control_max_bytes,
                         size_t control_max_messages)
    : max_bytes_(max_bytes),
      max_messages_(max_messages),
      control_max_bytes_(control_max_bytes != 0 ? control_max_bytes : max_bytes),
      control_max_messages_(control_max_messages != 0 ? control_max_messages : max_messages) {}

size_t ClientQueue::Push(uint32_t channel, std::string data, bool binary) {
  const size_t size = data.size();
  std::lock_guard<std::mutex> lock(mutex_);
  if (size > max_bytes_ || max_messages_ == 0) {
    ++dropped_;
    ++dropped_by_channel_[channel];
    return 1;
  }
  size_t dropped = 0;
  while (data_.size() + 1 > max_messages_ || data_bytes_ + size > max_bytes_) {
    DropOldestLocked(channel);
    ++dropped;
  }
  data_.push_back(QueuedFrame{channel, binary, false, std::move(data)});
  by_channel_[channel].push_back(std::prev(data_.end()));
  data_bytes_ += size;
  return dropped;
}

bool ClientQueue::PushControl(std::string data, bool binary) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (control_.size() + 1 > control_max_messages_ ||
      control_bytes_ + data.size() > control_max_bytes_) {
    return false;
  }
  control_bytes_ += data.size();
  control_.push_back(QueuedFrame{0, binary, true, std::move(data)});
  return true;
}

bool ClientQueue::Pop(QueuedFrame* out) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!control_.empty()) {
    *out = std::move(control_.front());
    control_.pop_front();
    control_bytes_ -= out->data.size();
    return true;
  }
  if (data_.empty()) return false;
  const auto it = data_.begin();
  *out = std::move(*it);
  // The oldest frame overall is the oldest of its channel.
  auto ch = by_channel_.find(out->channel);
  ch->second.pop_front();
  if (ch->second.empty()) by_channel_.erase(ch);
  data_bytes_ -= out->data.size();
  data_.erase(it);
  return true;
}

size_t ClientQueue::DiscardChannel(uint32_t channel) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto ch = by_channel_.find(channel);
  if (ch == by_channel_.end()) return 0;
  const size_t n = ch->second.size();
  for (const auto it : ch->second) {
    data_bytes_ -= it->data.size();
    data_.erase(it);
  }
  by_channel_.erase(ch);
  return n;
}

void ClientQueue::Clear() {
  std::lock_guard<std::mutex> lock(mutex_);
  data_.clear();
  by_channel_.clear();
  data_bytes_ = 0;
  control_.clear();
  control_bytes_ = 0;
}

void ClientQueue::DropOldestLocked(uint32_t channel) {
  auto ch = by_channel_.find(channel);
  if (ch == by_channel_.end()) ch = by_channel_.find(data_.front().channel);
  const List::iterator victim = ch->second.front();
  ch->second.pop_front();
  if (ch->second.empty()) by_channel_.erase(ch);
  ++dropped_;
  ++dropped_by_channel_[victim->channel];
  data_bytes_ -= victim->data.size();
  data_.erase(victim);
}

size_t ClientQueue::messages() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return data_.size();
}

size_t ClientQueue::bytes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return data_bytes_;
}

size_t ClientQueue::control_messages() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return control_.size();
}

uint64_t ClientQueue::dropped() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return dropped_;
}

std::map<uint32_t, uint64_t> ClientQueue::dropped_by_channel() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return dropped_by_channel_;
}

}  // namespace magpie::foxglove
