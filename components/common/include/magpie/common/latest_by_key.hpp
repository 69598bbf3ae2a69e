// The latest value per key, for at most `capacity` keys: what a component keeps of the samples
// other participants send it keyed by a name it does not control (e.g. each AgentState's
// agent_id). A flood of made-up keys cannot grow it: when it is full, a new key evicts the entry
// with the oldest stamp, or is dropped (counted) if it is older than every entry.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>

namespace magpie::common {

template <class T>
class LatestByKey {
 public:
  explicit LatestByKey(size_t capacity) : capacity_(capacity == 0 ? 1 : capacity) {}

  // Stores `value` (stamped `stamp_ns`) under `key`; false when dropped.
  bool Put(const std::string& key, const T& value, int64_t stamp_ns) {
    auto it = entries_.find(key);
    if (it != entries_.end()) {
      it->second = {value, stamp_ns};
      return true;
    }
    if (entries_.size() >= capacity_) {
      auto oldest = entries_.begin();
      for (auto jt = entries_.begin(); jt != entries_.end(); ++jt) {
        if (jt->second.stamp_ns < oldest->second.stamp_ns) oldest = jt;
      }
      if (oldest->second.stamp_ns >= stamp_ns) {
        ++dropped_;
        return false;
      }
      entries_.erase(oldest);
      ++evicted_;
    }
    entries_.emplace(key, Entry{value, stamp_ns});
    return true;
  }
  template <class F>
  void ForEach(F f) const {
    for (const auto& [key, e] : entries_) f(key, e.value);
  }
  size_t size() const { return entries_.size(); }
  void clear() { entries_.clear(); }
  uint64_t evicted() const { return evicted_; }
  uint64_t dropped() const { return dropped_; }

 private:
  struct Entry {
    T value;
    int64_t stamp_ns = 0;
  };
  size_t capacity_;
  std::map<std::string, Entry> entries_;
  uint64_t evicted_ = 0, dropped_ = 0;
};

}  // namespace magpie::common
