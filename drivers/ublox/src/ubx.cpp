#include "magpie/ublox/ubx.hpp"

#include "magpie/ublox/messages.hpp"

#include <cstring>
#include <stdexcept>
#include <utility>

namespace magpie::ublox {

Checksum Fletcher8(const uint8_t* data, size_t n) {
  Checksum c;
  for (size_t i = 0; i < n; ++i) {
    c.a = static_cast<uint8_t>(c.a + data[i]);
    c.b = static_cast<uint8_t>(c.b + c.a);
  }
  return c;
}

void AppendFrame(uint8_t cls, uint8_t id, const uint8_t* payload, size_t n, std::vector<uint8_t>* out) {
  if (n > 0xFFFF) throw std::length_error("UBX payload of " + std::to_string(n) + " bytes, at most 65535");
  const size_t start = out->size();
  out->reserve(start + n + kOverheadBytes);
  out->push_back(kSync1);
  out->push_back(kSync2);
  out->push_back(cls);
  out->push_back(id);
  out->push_back(static_cast<uint8_t>(n & 0xFF));
  out->push_back(static_cast<uint8_t>(n >> 8));
  if (n > 0) out->insert(out->end(), payload, payload + n);
  const Checksum c = Fletcher8(out->data() + start + 2, n + 4);
  out->push_back(c.a);
  out->push_back(c.b);
}

std::vector<uint8_t> EncodeFrame(uint8_t cls, uint8_t id, const std::vector<uint8_t>& payload) {
  std::vector<uint8_t> out;
  AppendFrame(cls, id, payload.data(), payload.size(), &out);
  return out;
}

std::vector<TrustedHeader> DefaultTrustedHeaders() {
  return {{NavPvt::kClass, NavPvt::kId, NavPvt::kLength},
          {NavHpposllh::kClass, NavHpposllh::kId, NavHpposllh::kLength},
          {Ack::kClass, Ack::kIdAck, Ack::kLength},
          {Ack::kClass, Ack::kIdNak, Ack::kLength}};
}

UbxParser::UbxParser(size_t max_payload, std::vector<TrustedHeader> trusted)
    : max_payload_(max_payload), trusted_(std::move(trusted)) {
  if (max_payload_ > 0xFFFF) max_payload_ = 0xFFFF;
}

void UbxParser::Feed(const uint8_t* data, size_t n, const Callback& on_frame) {
  counters_.bytes += n;
  if (n > 0) buf_.insert(buf_.end(), data, data + n);
  Process(on_frame);
  // At most one incomplete candidate (<= max_payload + 7 bytes) is left to move.
  if (head_ > 0) {
    buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(head_));
    head_ = 0;
  }
}

void UbxParser::Reset() {
  if (pending() > 0) Drop(pending());
  buf_.clear();
  head_ = 0;
}

void UbxParser::Drop(size_t n) {
  counters_.discarded_bytes += n;
  if (synced_) {
    ++counters_.resyncs;
    synced_ = false;
  }
  head_ += n;
}

bool UbxParser::ValidFrameAt(size_t p) const {
  const size_t end = buf_.size();
  if (p + kOverheadBytes > end || buf_[p] != kSync1 || buf_[p + 1] != kSync2) return false;
  const size_t length = static_cast<size_t>(buf_[p + 4]) | static_cast<size_t>(buf_[p + 5]) << 8;
  if (length > max_payload_ || p + length + kOverheadBytes > end) return false;
  const Checksum c = Fletcher8(&buf_[p + 2], length + 4);
  return c.a == buf_[p + length + 6] && c.b == buf_[p + length + 7];
}

bool UbxParser::Trusted(size_t p) const {
  const size_t length = static_cast<size_t>(buf_[p + 4]) | static_cast<size_t>(buf_[p + 5]) << 8;
  for (const TrustedHeader& h : trusted_) {
    if (h.cls == buf_[p + 2] && h.id == buf_[p + 3] && h.length == length) return true;
  }
  return false;
}

bool UbxParser::SyncInside(size_t from, size_t to) const {
  const size_t end = buf_.size();
  for (size_t p = from; p < to && p + 1 < end; ++p) {
    if (buf_[p] == kSync1 && buf_[p + 1] == kSync2) return true;
  }
  return false;
}

void UbxParser::Process(const Callback& on_frame) {
  for (;;) {
    const size_t end = buf_.size();
    // Hunt for the sync word; a lone 0xB5 at the very end may be its first half.
    size_t i = head_;
    while (i < end) {
      const void* hit = std::memchr(&buf_[i], kSync1, end - i);
      if (hit == nullptr) {
        i = end;
        break;
      }
      i = static_cast<size_t>(static_cast<const uint8_t*>(hit) - buf_.data());
      if (i + 1 == end || buf_[i + 1] == kSync2) break;
      ++i;
    }
    if (i > head_) Drop(i - head_);
    if (end - head_ < kHeaderBytes) return;

    const size_t length =
        static_cast<size_t>(buf_[head_ + 4]) | static_cast<size_t>(buf_[head_ + 5]) << 8;
    if (length > max_payload_) {
      ++counters_.oversize_frames;
      Drop(1);
      continue;
    }
    const size_t total = length + kOverheadBytes;
    if (end - head_ >= total) {
      const Checksum c = Fletcher8(&buf_[head_ + 2], length + 4);
      if (c.a == buf_[head_ + total - 2] && c.b == buf_[head_ + total - 1]) {
        FrameView f;
        f.cls = buf_[head_ + 2];
        f.id = buf_[head_ + 3];
        f.payload = &buf_[head_ + kHeaderBytes];
        f.length = length;
        ++counters_.frames;
        counters_.frame_bytes += total;
        synced_ = true;
        head_ += total;
        on_frame(f);
        continue;
      }
      // Broken. A sync word inside is the mark of a frame cut short by the next one.
      if (SyncInside(head_ + 2, head_ + total)) {
        ++counters_.truncated_frames;
      } else {
        ++counters_.checksum_errors;
      }
      Drop(1);
      continue;
    }
    // Incomplete. A trusted candidate waits for its bytes (at most length + 8) unless a complete
    // valid frame with a trusted header starts inside it; any other candidate yields to the first
    // trusted header or complete valid frame inside it.
    const bool trusted = Trusted(head_);
    size_t p = head_ + 2;
    bool superseded = false;
    while (p + kHeaderBytes <= end) {
      const void* hit = std::memchr(&buf_[p], kSync1, end - kHeaderBytes + 1 - p);
      if (hit == nullptr) break;
      p = static_cast<size_t>(static_cast<const uint8_t*>(hit) - buf_.data());
      if (buf_[p + 1] == kSync2 &&
          (trusted ? Trusted(p) && ValidFrameAt(p) : Trusted(p) || ValidFrameAt(p))) {
        superseded = true;
        break;
      }
      ++p;
    }
    if (!superseded) return;
    ++counters_.truncated_frames;
    Drop(p - head_);
  }
}

}  // namespace magpie::ublox
