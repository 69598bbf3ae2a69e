#include "magpie/recording/mcap_reader.hpp"
#include "mcap_format.hpp"

#include <lz4frame.h>
#include <sys/stat.h>
#include <zlib.h>
#include <zstd.h>

#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <exception>
#include <limits>
#include <utility>

namespace magpie::recording {
namespace {

using Bytes = std::vector<uint8_t>;
using namespace mcap;  // opcodes, magic, record prefix, Crc32 (mcap_format.hpp)

constexpr uint64_t kMessageFixed = 2 + 4 + 8 + 8;  // Message fields before data

uint64_t GetLe(const uint8_t* p, int n) {
  uint64_t v = 0;
  for (int i = 0; i < n; ++i) {
    v |= static_cast<uint64_t>(p[i]) << (8 * i);
  }
  return v;
}

// Bounds-checked little-endian field parser over one record's content; once a read runs past
// the end, ok() is false and every later read returns zero/empty.
class Parser {
public:
  Parser(const uint8_t* data, size_t size) : data_(data), size_(size) {}
  bool ok() const { return ok_; }
  size_t pos() const { return pos_; }
  size_t remaining() const { return size_ - pos_; }
  uint64_t Uint(int n) {
    if (!ok_ || remaining() < static_cast<size_t>(n)) {
      ok_ = false;
      return 0;
    }
    const uint64_t v = GetLe(data_ + pos_, n);
    pos_ += static_cast<size_t>(n);
    return v;
  }
  uint16_t U16() { return static_cast<uint16_t>(Uint(2)); }
  uint32_t U32() { return static_cast<uint32_t>(Uint(4)); }
  uint64_t U64() { return Uint(8); }
  // n raw bytes; nullptr (and !ok()) if fewer remain.
  const uint8_t* Take(uint64_t n) {
    if (!ok_ || remaining() < n) {
      ok_ = false;
      return nullptr;
    }
    const uint8_t* p = data_ + pos_;
    pos_ += static_cast<size_t>(n);
    return p;
  }
  std::string String() {  // uint32 length + bytes
    const uint32_t n = U32();
    const uint8_t* p = Take(n);
    return p == nullptr ? std::string() : std::string(reinterpret_cast<const char*>(p), n);
  }
  // Map<string, string>: uint32 byte length, then key/value pairs filling it exactly.
  std::map<std::string, std::string> StringMap() {
    std::map<std::string, std::string> out;
    const uint32_t n = U32();
    const uint8_t* p = Take(n);
    if (p == nullptr) {
      return out;
    }
    Parser inner(p, n);
    while (inner.ok() && inner.remaining() > 0) {
      std::string key = inner.String();
      std::string value = inner.String();
      if (inner.ok()) {
        out[std::move(key)] = std::move(value);
      }
    }
    ok_ = inner.ok();
    return out;
  }

private:
  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
  bool ok_ = true;
};

std::string Hex32(uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "0x%08" PRIx32, v);
  return buf;
}

std::string Hex8(uint8_t v) {
  char buf[8];
  std::snprintf(buf, sizeof(buf), "0x%02x", static_cast<unsigned>(v));
  return buf;
}

bool SameSchema(const McapSchema& a, const McapSchema& b) {
  return a.name == b.name && a.encoding == b.encoding && a.data == b.data;
}

bool SameChannel(const McapChannel& a, const McapChannel& b) {
  return a.schema_id == b.schema_id && a.topic == b.topic &&
         a.message_encoding == b.message_encoding && a.metadata == b.metadata;
}

}  // namespace

struct McapReader::Impl {
  std::FILE* file = nullptr;
  std::string path;
  uint64_t file_size = 0;  // as last seen by fstat
  uint64_t offset = 0;     // file offset of the next top-level record
  std::string profile;
  std::string library;
  std::map<uint16_t, McapSchema> schemas;
  std::map<uint16_t, McapChannel> channels;
  std::vector<McapMetadata> metadata;
  bool done = false;  // Next() returns false from now on
  bool truncated = false;
  std::string error;

  // The chunk being returned: its uncompressed records [chunk, chunk + chunk_size).
  Bytes content;       // content of the last top-level record read into memory
  Bytes decompressed;  // uncompressed chunk records (compressed chunks only)
  const uint8_t* chunk = nullptr;
  size_t chunk_size = 0;
  size_t chunk_pos = 0;
  uint64_t chunk_offset = 0;  // file offset of the Chunk record

  ZSTD_DCtx* zstd = nullptr;
  LZ4F_dctx* lz4 = nullptr;

  ~Impl() {
    Close();
    if (zstd != nullptr) {
      ZSTD_freeDCtx(zstd);
    }
    if (lz4 != nullptr) {
      LZ4F_freeDecompressionContext(lz4);
    }
  }

  void Close() {
    if (file != nullptr) {
      std::fclose(file);
      file = nullptr;
    }
  }

  void Reset() {
    Close();
    path.clear();
    file_size = offset = 0;
    profile.clear();
    library.clear();
    schemas.clear();
    channels.clear();
    metadata.clear();
    done = truncated = false;
    error.clear();
    content.clear();
    decompressed.clear();
    chunk = nullptr;
    chunk_size = chunk_pos = 0;
    chunk_offset = 0;
  }

  // Stops reading with `message` (prefixed with the file name) as the error.
  bool Fail(const std::string& message) {
    error = "MCAP file '" + path + "': " + message;
    done = true;
    chunk = nullptr;
    chunk_size = chunk_pos = 0;
    return false;
  }

  // Stops reading at a file cut short: not an error.
  bool EndTruncated() {
    truncated = true;
    done = true;
    return false;
  }

  bool RefreshSize() {
    struct stat st;
    if (fstat(fileno(file), &st) != 0) {
      return false;
    }
    file_size = static_cast<uint64_t>(st.st_size);
    return true;
  }

  // Whether `length` bytes from file offset `at` are inside the file (re-checking the size
  // once, in case the file grew since it was last looked at).
  bool InFile(uint64_t at, uint64_t length) {
    auto fits = [&]() { return at <= file_size && length <= file_size - at; };
    return fits() || (RefreshSize() && fits());
  }

  // Reads exactly n bytes into p; false on a short read (*read_error set if it was an I/O error
  // rather than the end of the file).
  bool ReadExact(void* p, size_t n, std::string* read_error) {
    if (n == 0) {
      return true;
    }
    errno = 0;
    const size_t got = std::fread(p, 1, n, file);
    if (got == n) {
      return true;
    }
    if (std::ferror(file) != 0) {
      *read_error = std::string("read failed: ") + (errno != 0 ? std::strerror(errno) : "I/O error");
    }
    return false;
  }

  // Reads `length` bytes of record content into `content`; false with done set (error or
  // truncation) otherwise.
  bool ReadContent(uint64_t length) {
    if (length > std::numeric_limits<size_t>::max()) {
      return Fail("record at offset " + std::to_string(offset) + " is too large for memory");
    }
    try {
      content.resize(static_cast<size_t>(length));
    } catch (const std::exception&) {
      return Fail("record at offset " + std::to_string(offset) + " (" + std::to_string(length) +
                  " bytes) does not fit in memory");
    }
    std::string read_error;
    if (!ReadExact(content.data(), content.size(), &read_error)) {
      return read_error.empty() ? EndTruncated() : Fail(read_error);
    }
    return true;
  }

  bool Open(const std::string& file_path, std::string* out_error) {
    Reset();
    path = file_path;
    auto fail = [&](const std::string& message) {
      if (path.empty()) {
        error = "MCAP reader: " + message;
        done = true;
      } else if (error.empty()) {  // (ReadContent may have set a complete error already)
        Fail(message);
      }
      truncated = false;
      Close();
      if (out_error != nullptr) {
        *out_error = error;
      }
      return false;
    };
    if (file_path.empty()) {
      return fail("no file path given (empty path)");
    }
    errno = 0;
    file = std::fopen(file_path.c_str(), "rb");
    if (file == nullptr) {
      return fail(std::string("cannot open: ") + (errno != 0 ? std::strerror(errno) : "fopen failed"));
    }
    RefreshSize();

    uint8_t magic[sizeof(kMagic)];
    std::string read_error;
    errno = 0;
    const size_t got = std::fread(magic, 1, sizeof(magic), file);
    if (std::ferror(file) != 0) {
      return fail(std::string("cannot read: ") + (errno != 0 ? std::strerror(errno) : "I/O error"));
    }
    if (got == 0) {
      return fail("the file is empty, not an MCAP file");
    }
    const bool magic_prefix = std::memcmp(magic, kMagic, got) == 0;
    if (got < sizeof(magic)) {
      return fail(magic_prefix ? "the file ends inside the leading magic (" + std::to_string(got) +
                                     " bytes): truncated before its Header"
                               : "not an MCAP file (" + std::to_string(got) +
                                     " bytes, no MCAP magic)");
    }
    if (!magic_prefix) {
      if (std::memcmp(magic, kMagic, 5) == 0) {
        return fail("unsupported MCAP major version " + Hex8(magic[5]) + " (this reader reads " +
                    Hex8(kMagic[5]) + ", '0')");
      }
      return fail("not an MCAP file (it does not start with the MCAP magic bytes)");
    }

    uint8_t prefix[kRecordPrefix];
    if (!ReadExact(prefix, sizeof(prefix), &read_error)) {
      return fail(read_error.empty() ? "the file ends before its Header record (truncated)"
                                     : read_error);
    }
    if (prefix[0] != kOpHeader) {
      return fail("the first record (opcode " + Hex8(prefix[0]) + ") is not a Header (0x01)");
    }
    const uint64_t length = GetLe(prefix + 1, 8);
    offset = sizeof(kMagic);
    if (!InFile(sizeof(kMagic) + kRecordPrefix, length)) {
      return fail("the Header record runs past the end of the file (truncated)");
    }
    if (!ReadContent(length)) {
      return fail("the file ends inside its Header record (truncated)");
    }
    Parser p(content.data(), content.size());
    profile = p.String();
    library = p.String();
    if (!p.ok()) {
      return fail("malformed Header record");
    }
    offset = sizeof(kMagic) + kRecordPrefix + length;
    done = false;
    truncated = false;
    return true;
  }

  // Where a record is, for error messages.
  std::string Where(bool in_chunk, size_t record_pos) const {
    return in_chunk ? "record at offset " + std::to_string(record_pos) + " of the chunk at offset " +
                          std::to_string(chunk_offset)
                    : "record at offset " + std::to_string(offset);
  }

  enum class Handled { kContinue, kMessage, kStop };

  // One Schema, Channel or Message record (inside a chunk or not); other opcodes are skipped.
  // `in_chunk` and `pos` (the record's offset in the chunk) only serve error messages.
  Handled Record(uint8_t op, const uint8_t* data, uint64_t length, bool in_chunk, size_t pos,
                 McapMessage* out) {
    Parser p(data, static_cast<size_t>(length));
    auto where = [&]() { return Where(in_chunk, pos); };
    switch (op) {
      case kOpSchema: {
        McapSchema s;
        s.id = p.U16();
        s.name = p.String();
        s.encoding = p.String();
        s.data = p.String();
        if (!p.ok()) {
          Fail("malformed Schema " + where());
          return Handled::kStop;
        }
        if (s.id == 0) {
          return Handled::kContinue;  // invalid id: ignored, as the specification says
        }
        const auto it = schemas.find(s.id);
        if (it == schemas.end()) {
          schemas.emplace(s.id, std::move(s));
        } else if (!SameSchema(it->second, s)) {
          Fail("Schema " + where() + " redefines schema id " + std::to_string(s.id) +
               " differently ('" + it->second.name + "' before, '" + s.name + "' now)");
          return Handled::kStop;
        }
        return Handled::kContinue;
      }
      case kOpChannel: {
        McapChannel c;
        c.id = p.U16();
        c.schema_id = p.U16();
        c.topic = p.String();
        c.message_encoding = p.String();
        c.metadata = p.StringMap();
        if (!p.ok()) {
          Fail("malformed Channel " + where());
          return Handled::kStop;
        }
        if (c.schema_id != 0 && schemas.count(c.schema_id) == 0) {
          Fail("Channel " + std::to_string(c.id) + " ('" + c.topic + "', " + where() +
               ") uses schema id " + std::to_string(c.schema_id) +
               ", which no earlier Schema record defines");
          return Handled::kStop;
        }
        const auto it = channels.find(c.id);
        if (it == channels.end()) {
          channels.emplace(c.id, std::move(c));
        } else if (!SameChannel(it->second, c)) {
          Fail("Channel " + where() + " redefines channel id " + std::to_string(c.id) +
               " differently ('" + it->second.topic + "' before, '" + c.topic + "' now)");
          return Handled::kStop;
        }
        return Handled::kContinue;
      }
      case kOpMessage: {
        if (length < kMessageFixed) {
          Fail("Message " + where() + " is too short (" + std::to_string(length) + " bytes)");
          return Handled::kStop;
        }
        const uint16_t channel_id = p.U16();
        if (channels.count(channel_id) == 0) {
          Fail("Message " + where() + " is on channel " + std::to_string(channel_id) +
               ", which no earlier Channel record defines");
          return Handled::kStop;
        }
        out->channel_id = channel_id;
        out->sequence = p.U32();
        out->log_time_ns = p.U64();
        out->publish_time_ns = p.U64();
        const size_t n = p.remaining();
        const uint8_t* bytes = p.Take(n);
        try {
          out->data.assign(bytes, bytes + n);
        } catch (const std::exception&) {
          Fail("Message " + where() + " (" + std::to_string(n) + " bytes) does not fit in memory");
          return Handled::kStop;
        }
        return Handled::kMessage;
      }
      default:
        return Handled::kContinue;  // Message Index, Attachment, Metadata, private, unknown...
    }
  }

  bool Decompress(const std::string& compression, const uint8_t* src, size_t src_size,
                  size_t size) {
    try {
      decompressed.resize(size == 0 ? 1 : size);  // never a null data()
    } catch (const std::exception&) {
      return Fail("chunk at offset " + std::to_string(chunk_offset) + ": uncompressed size " +
                  std::to_string(size) + " does not fit in memory");
    }
    const std::string what = "chunk at offset " + std::to_string(chunk_offset) + ": ";
    if (compression == "zstd") {
      if (zstd == nullptr && (zstd = ZSTD_createDCtx()) == nullptr) {
        return Fail(what + "cannot create a zstd context");
      }
      // A single frame that states its size must state the chunk's uncompressed size.
      const unsigned long long frame_size = ZSTD_getFrameContentSize(src, src_size);
      if (frame_size == ZSTD_CONTENTSIZE_ERROR) {
        return Fail(what + "zstd decompression failed (not a zstd frame)");
      }
      if (frame_size != ZSTD_CONTENTSIZE_UNKNOWN && frame_size != size &&
          ZSTD_findFrameCompressedSize(src, src_size) == src_size) {
        return Fail(what + "zstd frame holds " + std::to_string(frame_size) +
                    " bytes, the chunk says " + std::to_string(size));
      }
      const size_t n = ZSTD_decompressDCtx(zstd, decompressed.data(), size, src, src_size);
      if (ZSTD_isError(n) != 0u) {
        return Fail(what + "zstd decompression failed (" + ZSTD_getErrorName(n) + ")");
      }
      if (n != size) {
        return Fail(what + "zstd decompressed to " + std::to_string(n) +
                    " bytes, the chunk says " + std::to_string(size));
      }
      return true;
    }
    // LZ4 frame format, possibly several frames back to back.
    if (lz4 == nullptr) {
      if (LZ4F_isError(LZ4F_createDecompressionContext(&lz4, LZ4F_VERSION)) != 0u) {
        lz4 = nullptr;
        return Fail(what + "cannot create an lz4 context");
      }
    } else {
      LZ4F_resetDecompressionContext(lz4);
    }
    size_t in_pos = 0;
    size_t out_pos = 0;
    size_t hint = 1;
    {
      LZ4F_frameInfo_t info;
      std::memset(&info, 0, sizeof(info));
      size_t in_n = src_size;
      hint = LZ4F_getFrameInfo(lz4, &info, src, &in_n);
      if (LZ4F_isError(hint) != 0u) {
        return Fail(what + "lz4 decompression failed (" + LZ4F_getErrorName(hint) + ")");
      }
      if (info.contentSize != 0 && info.contentSize != size) {
        return Fail(what + "lz4 frame holds " + std::to_string(info.contentSize) +
                    " bytes, the chunk says " + std::to_string(size));
      }
      in_pos = in_n;
    }
    while (in_pos < src_size) {
      size_t in_n = src_size - in_pos;
      size_t out_n = size - out_pos;
      hint = LZ4F_decompress(lz4, decompressed.data() + out_pos, &out_n, src + in_pos, &in_n,
                             nullptr);
      if (LZ4F_isError(hint) != 0u) {
        return Fail(what + "lz4 decompression failed (" + LZ4F_getErrorName(hint) + ")");
      }
      in_pos += in_n;
      out_pos += out_n;
      if (hint != 0 && in_n == 0 && out_n == 0) {
        return Fail(what + "lz4 data decompresses to more than the chunk's " +
                    std::to_string(size) + " bytes");
      }
    }
    if (hint != 0) {
      return Fail(what + "lz4 decompression failed (the frame is incomplete)");
    }
    if (out_pos != size) {
      return Fail(what + "lz4 decompressed to " + std::to_string(out_pos) +
                  " bytes, the chunk says " + std::to_string(size));
    }
    return true;
  }

  // Decodes the Chunk record in `content` (at file offset `offset`): decompression, CRC, and a
  // walk over its record framing, so a damaged chunk fails before any of its messages is
  // returned.
  bool LoadChunk() {
    chunk_offset = offset;
    const std::string what = "chunk at offset " + std::to_string(chunk_offset) + ": ";
    Parser p(content.data(), content.size());
    p.U64();  // message_start_time
    p.U64();  // message_end_time
    const uint64_t uncompressed_size = p.U64();
    const uint32_t uncompressed_crc = p.U32();
    const std::string compression = p.String();
    const uint64_t records_size = p.U64();
    const uint8_t* records = p.Take(records_size);  // fields after records, if any: ignored
    if (!p.ok()) {
      return Fail(what + "malformed Chunk record (its records run past the record's length)");
    }
    if (uncompressed_size > std::numeric_limits<size_t>::max()) {
      return Fail(what + "uncompressed size " + std::to_string(uncompressed_size) +
                  " is too large");
    }
    const auto size = static_cast<size_t>(uncompressed_size);
    if (compression.empty()) {
      if (records_size != uncompressed_size) {
        return Fail(what + "uncompressed chunk of " + std::to_string(records_size) +
                    " bytes says its uncompressed size is " + std::to_string(uncompressed_size));
      }
      chunk = records;
    } else if (compression == "zstd" || compression == "lz4") {
      if (!Decompress(compression, records, static_cast<size_t>(records_size), size)) {
        return false;
      }
      chunk = decompressed.data();
    } else {
      return Fail(what + "unsupported compression '" + compression + "'");
    }
    chunk_size = size;
    chunk_pos = 0;
    if (uncompressed_crc != 0) {
      const uint32_t crc =
          Crc32(0, chunk, size);
      if (crc != uncompressed_crc) {
        return Fail(what + "CRC mismatch (the chunk says " + Hex32(uncompressed_crc) +
                    ", its records have " + Hex32(crc) + "): the file is corrupt");
      }
    }
    for (size_t pos = 0; pos < size;) {
      if (size - pos < kRecordPrefix) {
        return Fail(what + "the record at offset " + std::to_string(pos) +
                    " of the chunk runs past the end of the chunk (" + std::to_string(size) +
                    " bytes)");
      }
      const uint8_t op = chunk[pos];
      const uint64_t length = GetLe(chunk + pos + 1, 8);
      if (op == 0) {
        return Fail(what + "invalid opcode 0x00 at offset " + std::to_string(pos) +
                    " of the chunk");
      }
      if (length > size - pos - kRecordPrefix) {
        return Fail(what + "the record at offset " + std::to_string(pos) + " of the chunk (" +
                    std::to_string(length) + " bytes) runs past the end of the chunk (" +
                    std::to_string(size) + " bytes)");
      }
      pos += kRecordPrefix + static_cast<size_t>(length);
    }
    return true;
  }

  bool Next(McapMessage* out) {
    if (done) {
      return false;
    }
    if (file == nullptr) {
      if (error.empty()) {
        error = "MCAP reader: no file open";
      }
      done = true;
      return false;
    }
    if (out == nullptr) {
      return Fail("Next() needs somewhere to put the message (null pointer)");
    }
    for (;;) {
      // Records of the current chunk first (their framing was checked by LoadChunk).
      while (chunk_pos < chunk_size) {
        const size_t pos = chunk_pos;
        const uint8_t op = chunk[pos];
        const uint64_t length = GetLe(chunk + pos + 1, 8);
        chunk_pos = pos + kRecordPrefix + static_cast<size_t>(length);
        const Handled h =
            op == kOpSchema || op == kOpChannel || op == kOpMessage
                ? Record(op, chunk + pos + kRecordPrefix, length, true, pos, out)
                : Handled::kContinue;
        if (h == Handled::kMessage) {
          return true;
        }
        if (h == Handled::kStop) {
          return false;
        }
      }
      chunk = nullptr;
      chunk_size = chunk_pos = 0;

      // The next top-level record.
      uint8_t prefix[kRecordPrefix];
      std::string read_error;
      if (!ReadExact(prefix, sizeof(prefix), &read_error)) {
        return read_error.empty() ? EndTruncated() : Fail(read_error);
      }
      const uint8_t op = prefix[0];
      const uint64_t length = GetLe(prefix + 1, 8);
      if (!InFile(offset + kRecordPrefix, length)) {
        return EndTruncated();  // the cut tail of the file
      }
      const uint64_t next_offset = offset + kRecordPrefix + length;
      switch (op) {
        case kOpDataEnd:
        case kOpFooter:  // no DataEnd (malformed but harmless): the data ends here too
          done = true;
          return false;
        case kOpHeader:
          return Fail("second Header " + Where(false, 0));
        case 0x00:
          return Fail("invalid opcode 0x00 at offset " + std::to_string(offset) +
                      " (corrupt, or zero-filled after a crash)");
        case kOpSchema:
        case kOpChannel:
        case kOpMessage: {
          if (!ReadContent(length)) {
            return false;
          }
          const Handled h = Record(op, content.data(), length, false, 0, out);
          offset = next_offset;
          if (h == Handled::kMessage) {
            return true;
          }
          if (h == Handled::kStop) {
            return false;
          }
          break;
        }
        case kOpMetadata: {
          if (!ReadContent(length)) {
            return false;
          }
          Parser p(content.data(), content.size());
          McapMetadata md;
          md.offset = offset;
          md.name = p.String();
          md.metadata = p.StringMap();
          if (!p.ok()) {
            return Fail("malformed Metadata " + Where(false, 0) +
                        " (expected a name and a map of strings)");
          }
          metadata.push_back(std::move(md));
          offset = next_offset;
          break;
        }
        case kOpChunk:
          if (!ReadContent(length) || !LoadChunk()) {
            return false;
          }
          offset = next_offset;
          break;
        default:  // skipped without reading: Message Index, Attachment, ...
          if (length > static_cast<uint64_t>(std::numeric_limits<off_t>::max()) ||
              fseeko(file, static_cast<off_t>(length), SEEK_CUR) != 0) {
            return Fail("cannot seek past the " + Where(false, 0) + ": " + std::strerror(errno));
          }
          offset = next_offset;
          break;
      }
    }
  }
};

McapReader::McapReader() : impl_(std::make_unique<Impl>()) {}
McapReader::~McapReader() = default;
McapReader::McapReader(McapReader&&) noexcept = default;
McapReader& McapReader::operator=(McapReader&&) noexcept = default;

bool McapReader::Open(const std::string& path, std::string* error) {
  return impl_->Open(path, error);
}

bool McapReader::Next(McapMessage* out) { return impl_->Next(out); }

const std::map<uint16_t, McapSchema>& McapReader::schemas() const { return impl_->schemas; }
const std::map<uint16_t, McapChannel>& McapReader::channels() const { return impl_->channels; }
const std::vector<McapMetadata>& McapReader::metadata() const { return impl_->metadata; }
const std::string& McapReader::profile() const { return impl_->profile; }
const std::string& McapReader::library() const { return impl_->library; }
const std::string& McapReader::path() const { return impl_->path; }
bool McapReader::is_open() const { return impl_->file != nullptr; }
bool McapReader::truncated() const { return impl_->truncated; }
const std::string& McapReader::error() const { return impl_->error; }

}  // namespace magpie::recording
