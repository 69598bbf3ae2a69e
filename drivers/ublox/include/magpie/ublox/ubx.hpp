// UBX framing (u-blox receivers' binary protocol) and a streaming parser that resynchronises.
//
//   0xB5 0x62 | class | id | length (u16 little-endian) | payload (length bytes) | CK_A CK_B
//
// CK_A/CK_B: 8-bit Fletcher checksum over class, id, length and payload. Pure: no DDS, no I/O.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

namespace magpie::ublox {

constexpr uint8_t kSync1 = 0xB5;
constexpr uint8_t kSync2 = 0x62;
constexpr size_t kHeaderBytes = 6;    // sync (2), class, id, length (2)
constexpr size_t kOverheadBytes = 8;  // header + checksum

struct Checksum {
  uint8_t a = 0;
  uint8_t b = 0;
  bool operator==(const Checksum& o) const { return a == o.a && b == o.b; }
};

// 8-bit Fletcher over `n` bytes (class .. payload of a frame).
Checksum Fletcher8(const uint8_t* data, size_t n);

// Appends the whole frame (sync .. checksum) to `out`. `n` must be <= 65535.
void AppendFrame(uint8_t cls, uint8_t id, const uint8_t* payload, size_t n, std::vector<uint8_t>* out);
std::vector<uint8_t> EncodeFrame(uint8_t cls, uint8_t id, const std::vector<uint8_t>& payload);

// A checksum-verified frame; `payload` points into the parser's buffer and is valid only during
// the callback that receives it.
struct FrameView {
  uint8_t cls = 0;
  uint8_t id = 0;
  const uint8_t* payload = nullptr;
  size_t length = 0;
};

// What the parser saw. Invariant (checked by the fuzz tests):
//   bytes == frame_bytes + discarded_bytes + pending()
struct ParserCounters {
  uint64_t bytes = 0;             // fed
  uint64_t frames = 0;            // valid frames delivered
  uint64_t frame_bytes = 0;       // bytes of those frames (sync .. checksum)
  uint64_t discarded_bytes = 0;   // bytes not part of any valid frame
  uint64_t resyncs = 0;           // runs of discarded bytes: times sync was lost and hunted for
  uint64_t checksum_errors = 0;   // complete candidates with a wrong CK_A/CK_B, no sync inside
  uint64_t truncated_frames = 0;  // candidates cut short: another frame starts inside them
  uint64_t oversize_frames = 0;   // length field above the parser's max_payload
  uint64_t broken() const { return checksum_errors + truncated_frames + oversize_frames; }
};

// A message whose payload length is known: a candidate frame with this class, id and length is
// trusted to be one (see UbxParser).
struct TrustedHeader {
  uint8_t cls = 0;
  uint8_t id = 0;
  uint16_t length = 0;
};
// NAV-PVT (92), NAV-HPPOSLLH (36), ACK-ACK and ACK-NAK (2): what the driver decodes.
std::vector<TrustedHeader> DefaultTrustedHeaders();

// Feed it bytes as they arrive, in chunks of any size; it calls back once per valid frame, in
// stream order. A candidate frame (sync word + header) that turns out broken costs only its own
// bytes: the parser drops the sync byte and hunts again from the next byte, so a frame that
// starts inside a truncated or corrupted one is still found.
//
// While a candidate is incomplete, the parser waits for the rest if its header is a trusted
// one (class, id and length of a message it knows: at most length + 8 bytes), unless a complete
// valid frame with a trusted header starts inside it. Any other candidate (a length field hit
// by noise, a header made of a cut frame's bytes and the next frame's, a message the driver does
// not decode) yields at once to a trusted header or a complete valid frame that starts inside
// it. So a broken candidate never holds back the frames after it until max_payload bytes have
// arrived (they would be stamped late), and a frame the driver decodes is never given up for a
// short valid frame that happens to lie inside its payload (such as B5 62 00 00 00 00 00 00).
class UbxParser {
 public:
  using Callback = std::function<void(const FrameView&)>;
  static constexpr size_t kDefaultMaxPayload = 2048;

  explicit UbxParser(size_t max_payload = kDefaultMaxPayload,
                     std::vector<TrustedHeader> trusted = DefaultTrustedHeaders());

  // The callback must not call Feed() or Reset() of this parser.
  void Feed(const uint8_t* data, size_t n, const Callback& on_frame);
  // Drops the pending bytes (counted as discarded), e.g. after the port was flushed.
  void Reset();

  size_t pending() const { return buf_.size() - head_; }
  size_t max_payload() const { return max_payload_; }
  const ParserCounters& counters() const { return counters_; }

 private:
  void Process(const Callback& on_frame);
  void Drop(size_t n);
  // True if a valid frame starts at `p` and ends within the buffer.
  bool ValidFrameAt(size_t p) const;
  bool Trusted(size_t p) const;  // the header at `p` (6 bytes available) is a trusted one
  // Is there a sync word starting in [from, to) (its second byte may lie at `to`)?
  bool SyncInside(size_t from, size_t to) const;

  size_t max_payload_;
  std::vector<TrustedHeader> trusted_;
  std::vector<uint8_t> buf_;
  size_t head_ = 0;     // first pending byte
  bool synced_ = true;  // no bytes discarded since the last valid frame (or the start)
  ParserCounters counters_;
};

}  // namespace magpie::ublox
