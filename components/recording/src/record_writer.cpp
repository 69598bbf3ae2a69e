#include "magpie/recording/record_writer.hpp"

#include <chrono>
#include <filesystem>

#include "magpie/recording/record_metadata.hpp"
#include "magpie/recording/selection.hpp"

namespace magpie::recording {

RecordWriter::RecordWriter(RecordQueue* queue, RecordWriterOptions options, DescribeTopic describe)
    : queue_(queue), options_(std::move(options)), describe_(std::move(describe)) {}

RecordWriter::~RecordWriter() { Stop(); }

std::string RecordWriter::PathOf(size_t index) const {
  if (options_.split_bytes == 0 && options_.split_duration_s <= 0.0) return options_.output;
  const std::filesystem::path p(options_.output);
  return (p.parent_path() / p.stem()).string() + "_" + std::to_string(index) + ".mcap";
}

bool RecordWriter::OpenNext(std::string* error) {
  size_t index = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    index = stats_.files.size();
  }
  const std::string path = PathOf(index);
  McapWriterOptions w;
  w.compression = options_.compression;
  w.chunk_size = options_.chunk_bytes;
  w.crc = options_.crc;
  std::unique_ptr<McapSink> sink =
      options_.open_sink ? options_.open_sink(path, error) : OpenFileSink(path, error);
  if (sink == nullptr) return false;
  writer_ = std::make_unique<McapWriter>();
  if (!writer_->Open(std::move(sink), path, w, error)) {
    writer_.reset();
    return false;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stats_.files.push_back(path);
  }
  channels_.clear();
  file_written_.clear();
  file_start_ns_ = 0;
  file_started_ = false;
  drops_at_open_ = queue_->stats().dropped_by_topic;
  return true;
}

bool RecordWriter::CloseCurrent(const char* closed_by, std::string* error) {
  if (!writer_) return true;
  const RecordQueueStats q = queue_->stats();
  auto name = [this](const std::string& topic) {
    auto it = channel_topic_.find(topic);
    if (it == channel_topic_.end()) {
      it = channel_topic_.emplace(topic, describe_(topic).channel_topic).first;
    }
    return it->second;
  };
  RecordFileMetadata md;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    md.file_index = static_cast<uint32_t>(stats_.files.size() - 1);
  }
  md.closed_by = closed_by;
  md.written = writer_->message_count();
  for (const auto& [topic, n] : file_written_) md.written_by_topic[name(topic)] += n;
  for (const auto& [topic, n] : q.dropped_by_topic) {
    const auto at_open = drops_at_open_.find(topic);
    const uint64_t d = n - (at_open == drops_at_open_.end() ? 0 : at_open->second);
    if (d == 0) continue;
    md.dropped_by_topic[name(topic)] += d;
    md.dropped += d;
  }
  md.dropped_since_start = q.dropped;
  md.queue_max_bytes = queue_->max_bytes();
  md.queue_high_water_bytes = q.high_water_bytes;
  for (const std::string& t : BulkTypes()) md.bulk_types += (md.bulk_types.empty() ? "" : ",") + t;
  // After a failed write the file cannot take the record (the failure sticks); Close() then
  // reports that failure.
  bool ok = !write_error_.empty() ||
            writer_->WriteMetadata(kRecorderMetadataName, ToMetadata(md), error);
  std::string close_error;
  if (!writer_->Close(&close_error) && ok) {
    ok = false;
    if (error) *error = close_error;
  }
  bytes_done_ += writer_->bytes_written();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stats_.bytes = bytes_done_;
  }
  writer_.reset();
  return ok;
}

bool RecordWriter::Write(const RecordedSample& s, std::string* error) {
  if (writer_ && file_started_ &&
      ((options_.split_bytes > 0 && writer_->bytes_written() >= options_.split_bytes) ||
       (options_.split_duration_s > 0.0 && s.log_time_ns >= file_start_ns_ &&
        static_cast<double>(s.log_time_ns - file_start_ns_) >= options_.split_duration_s * 1e9))) {
    if (!CloseCurrent("split", error) || !OpenNext(error)) return false;
  }
  if (!writer_) {
    if (error) *error = "recorder: no file open";
    return false;
  }
  if (!file_started_) {
    file_started_ = true;
    file_start_ns_ = s.log_time_ns;
  }
  auto it = channels_.find(s.topic);
  if (it == channels_.end()) {
    const ChannelDescription d = describe_(s.topic);
    uint16_t schema_id = 0;  // no schema: a type that is not ours
    if (!d.schema_name.empty()) {
      schema_id = writer_->AddSchema(d.schema_name, d.schema_encoding, d.schema_data, error);
      if (schema_id == 0) return false;
    }
    const uint16_t id = writer_->AddChannel(d.channel_topic, "cdr", schema_id, d.metadata, error);
    if (id == 0) return false;
    it = channels_.emplace(s.topic, id).first;
    channel_topic_[s.topic] = d.channel_topic;
    std::lock_guard<std::mutex> lock(mutex_);
    stats_.type_by_topic[s.topic] = d.type;
  }
  if (s.deferred) {
    // Serialised straight into the chunk: the published object's only copy in the recorder.
    bool serialised = true;
    const bool ok = writer_->WriteInPlace(
        it->second, s.sequence, s.log_time_ns, s.publish_time_ns, s.deferred->size(),
        [&](uint8_t* out, size_t capacity, size_t* length) {
          serialised = s.deferred->Serialize(out, capacity, length);
          return serialised;
        },
        error);
    if (!ok && !serialised) {
      std::lock_guard<std::mutex> lock(mutex_);
      ++stats_.unserialisable;
      return true;  // this sample is lost (counted); the file is fine
    }
    if (!ok) return false;
  } else if (!writer_->Write(it->second, s.sequence, s.log_time_ns, s.publish_time_ns,
                             s.data.data(), s.data.size(), error)) {
    return false;
  }
  ++file_written_[s.topic];
  std::lock_guard<std::mutex> lock(mutex_);
  ++stats_.written;
  ++stats_.written_by_topic[s.topic];
  stats_.bytes = bytes_done_ + writer_->bytes_written();
  return true;
}

void RecordWriter::Loop() {
  const auto flush_period = std::chrono::duration<double>(options_.flush_period_s);
  const auto wait = std::min<std::chrono::milliseconds>(
      std::chrono::milliseconds(100),
      std::max(std::chrono::milliseconds(1),
               std::chrono::duration_cast<std::chrono::milliseconds>(flush_period)));
  auto last_flush = std::chrono::steady_clock::now();
  RecordedSample s;
  for (;;) {
    const bool got = queue_->Pop(&s, wait);
    if (!got && queue_->Drained()) break;
    std::string error;
    if (got) {
      if (write_error_.empty() && !Write(s, &error)) write_error_ = error;
      if (!write_error_.empty()) {  // this sample and every later one: not in any file
        std::lock_guard<std::mutex> lock(mutex_);
        ++stats_.discarded;
      }
    }
    const auto now = std::chrono::steady_clock::now();
    if (writer_ && write_error_.empty() && now - last_flush >= flush_period) {
      last_flush = now;
      if (!writer_->Flush(&error)) write_error_ = error;
    }
  }
  std::string error;
  if (!CloseCurrent("stop", &error) && write_error_.empty()) write_error_ = error;
}

bool RecordWriter::Start(std::string* error) {
  if (started_) {
    if (error) *error = "recorder: already started";
    return false;
  }
  if (!describe_) {
    if (error) *error = "recorder: no topic description given (DescribeTopic)";
    return false;
  }
  if (!OpenNext(error)) return false;
  started_ = true;
  thread_ = std::thread([this] { Loop(); });
  return true;
}

bool RecordWriter::Stop(std::string* error) {
  queue_->Close();
  if (thread_.joinable()) thread_.join();
  if (!write_error_.empty()) {
    if (error) *error = write_error_;
    return false;
  }
  return true;
}

RecordWriterStats RecordWriter::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

}  // namespace magpie::recording
