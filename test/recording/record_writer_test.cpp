// The recorder's writer side (RecordWriter) on a disk the test controls: a sink whose every
// write waits until the test grants it. So the test stalls the "disk" exactly where it wants,
// overloads the queue, and checks the drop policy (bulk first), that every drop is counted the
// same way in the queue, in the file's magpie_recorder metadata and as pushed - written, and
// that the producer never waits for the disk. No sleeps: every wait is on a condition.
// Also: the metadata's text form, split files each with their own counts, and `info`.
#include "magpie/recording/record_writer.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "magpie/recording/mcap_info.hpp"
#include "magpie/recording/mcap_reader.hpp"
#include "magpie/recording/record_metadata.hpp"
#include "magpie/recording/selection.hpp"

namespace magpie::recording {
namespace {

using std::chrono::seconds;

// Safety net only: a condition that does not come true within this is a failure, not a wait.
constexpr auto kNever = seconds(60);

std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() /
          ("magpie_record_writer_" + std::to_string(::getpid()) + "_" + name))
      .string();
}

// The disk: writes pass only as far as the test has granted them.
struct Gate {
  std::mutex mutex;
  std::condition_variable cv;
  uint64_t granted = 0;  // writes allowed so far, cumulative
  uint64_t done = 0;     // writes completed
  bool waiting = false;  // a Write() is held at the gate now
  bool open = false;     // every write passes

  void Grant(uint64_t n) {
    std::lock_guard<std::mutex> lock(mutex);
    granted += n;
    cv.notify_all();
  }
  void OpenFully() {
    std::lock_guard<std::mutex> lock(mutex);
    open = true;
    cv.notify_all();
  }
  // Until `n` writes are done and the next one is held at the gate (the writer thread is then
  // stuck in the sink with one sample it took from the queue).
  bool WaitHeldAfter(uint64_t n) {
    std::unique_lock<std::mutex> lock(mutex);
    return cv.wait_for(lock, kNever, [&] { return done == n && waiting; });
  }
  bool Held() {
    std::lock_guard<std::mutex> lock(mutex);
    return waiting;
  }
  uint64_t Done() {
    std::lock_guard<std::mutex> lock(mutex);
    return done;
  }
};

class GatedSink final : public McapSink {
 public:
  GatedSink(std::unique_ptr<McapSink> file, std::shared_ptr<Gate> gate)
      : file_(std::move(file)), gate_(std::move(gate)) {}
  bool Write(const uint8_t* data, size_t size, std::string* error) override {
    {
      std::unique_lock<std::mutex> lock(gate_->mutex);
      gate_->waiting = true;
      gate_->cv.notify_all();
      gate_->cv.wait(lock, [&] { return gate_->open || gate_->done < gate_->granted; });
      gate_->waiting = false;
    }
    const bool ok = file_->Write(data, size, error);
    std::lock_guard<std::mutex> lock(gate_->mutex);
    ++gate_->done;
    gate_->cv.notify_all();
    return ok;
  }
  bool Flush(std::string* error) override { return file_->Flush(error); }
  bool Sync(std::string* error) override { return file_->Sync(error); }
  bool Close(std::string* error) override { return file_->Close(error); }

 private:
  std::unique_ptr<McapSink> file_;
  std::shared_ptr<Gate> gate_;
};

RecordWriterOptions GatedOptions(const std::string& path, const std::shared_ptr<Gate>& gate) {
  RecordWriterOptions o;
  o.output = path;
  o.compression = McapWriterOptions::Compression::kNone;
  o.chunk_bytes = 0;  // one chunk, so one sink write, per message
  o.open_sink = [gate](const std::string& p, std::string* error) -> std::unique_ptr<McapSink> {
    std::unique_ptr<McapSink> file = OpenFileSink(p, error);
    if (!file) return nullptr;
    return std::make_unique<GatedSink>(std::move(file), gate);
  };
  return o;
}

ChannelDescription Describe(const std::string& topic) {
  ChannelDescription d;
  d.channel_topic = topic.substr(2);  // rt/mav1/imu -> /mav1/imu
  d.type = topic.find("image") != std::string::npos ? "sensor_msgs::msg::dds_::Image_"
                                                    : "sensor_msgs::msg::dds_::Imu_";
  return d;
}

const std::string kImage = "rt/mav1/camera/image_raw";
const std::vector<std::string> kControl = {"rt/mav1/imu", "rt/mav1/odometry",
                                           "rt/mav1/attitude_thrust_command"};

// The producer's side of the test: what it offered, per topic.
struct Producer {
  explicit Producer(RecordQueue* q) : queue(q) {}
  RecordQueue* queue;
  std::map<std::string, uint32_t> sequence;
  std::map<std::string, uint64_t> offered;
  uint64_t controls_dropped = 0;

  bool Push(const std::string& topic, size_t bytes) {
    RecordedSample s;
    s.topic = topic;
    s.sequence = ++sequence[topic];
    s.log_time_ns = 1000 + Total();
    s.publish_time_ns = s.log_time_ns;
    s.data.assign(bytes, static_cast<uint8_t>(s.sequence));
    s.bulk = IsBulkType(Describe(topic).type);
    ++offered[topic];
    const bool bulk = s.bulk;
    const bool kept = queue->Push(std::move(s));
    if (!kept && !bulk) {
      ++controls_dropped;
      // The policy: a control sample is only dropped when no bulk sample is left to drop.
      EXPECT_EQ(queue->stats().queued_bulk, 0u) << topic << " #" << sequence[topic]
                                                << " dropped while images were queued";
    }
    return kept;
  }
  uint64_t Total() const {
    uint64_t n = 0;
    for (const auto& [t, k] : offered) n += k;
    return n;
  }
};

struct FileContents {
  std::map<std::string, uint64_t> by_topic;             // channel topic -> messages
  std::map<std::string, std::vector<uint32_t>> sequences;  // in file order
  uint64_t total = 0;
  std::vector<McapMetadata> metadata;
  bool truncated = false;
  std::string error;
};
FileContents Read(const std::string& path) {
  FileContents f;
  McapReader reader;
  std::string error;
  EXPECT_TRUE(reader.Open(path, &error)) << error;
  McapMessage m;
  while (reader.Next(&m)) {
    const std::string& topic = reader.channels().at(m.channel_id).topic;
    ++f.by_topic[topic];
    f.sequences[topic].push_back(m.sequence);
    ++f.total;
  }
  f.metadata = reader.metadata();
  f.truncated = reader.truncated();
  f.error = reader.error();
  return f;
}

RecordFileMetadata RecorderMetadata(const FileContents& f) {
  RecordFileMetadata md;
  size_t found = 0;
  for (const McapMetadata& m : f.metadata) {
    if (m.name != kRecorderMetadataName) continue;
    ++found;
    std::string error;
    EXPECT_TRUE(FromMetadata(m.metadata, &md, &error)) << error;
  }
  EXPECT_EQ(found, 1u) << "one magpie_recorder metadata record per file";
  return md;
}

// A disk slower than the samples: stalled, then throttled to fewer writes than samples
// arrive, then stalled again under control samples alone.
TEST(RecordWriter, SlowDiskDropsBulkFirstCountsEveryDropAndNeverBlocksTheProducer) {
  const std::string path = TempPath("slow.mcap");
  auto gate = std::make_shared<Gate>();
  constexpr size_t kQueueBytes = 64 * 1024;
  constexpr size_t kImageBytes = 10 * 1024;
  constexpr size_t kControlBytes = 100;
  RecordQueue queue(kQueueBytes);
  RecordWriter writer(&queue, GatedOptions(path, gate), Describe);
  Producer producer(&queue);
  gate->Grant(1);  // the magic and Header
  std::string error;
  ASSERT_TRUE(writer.Start(&error)) << error;
  ASSERT_TRUE(producer.Push(kControl[0], kControlBytes));
  ASSERT_TRUE(gate->WaitHeldAfter(1)) << "the writer took the sample and is stuck in the sink";
  uint64_t writes = 1;

  // Stalled disk: bursts of one image and ten control samples. Each Push returns on this thread
  // while the writer thread is held inside the sink, so a push never waits for the disk.
  auto burst = [&] {
    producer.Push(kImage, kImageBytes);
    EXPECT_TRUE(gate->Held()) << "push returned while the disk is stalled";
    for (int k = 0; k < 10; ++k) {
      EXPECT_TRUE(producer.Push(kControl[k % kControl.size()], kControlBytes))
          << "a control sample dropped while images could be";
      EXPECT_TRUE(gate->Held());
    }
  };
  for (int round = 0; round < 20; ++round) burst();
  const uint64_t stalled_drops = queue.stats().dropped;
  EXPECT_GT(stalled_drops, 0u) << "the queue overflowed";
  EXPECT_EQ(queue.stats().dropped_by_topic.count(kImage) ? queue.stats().dropped_by_topic.at(kImage) : 0,
            stalled_drops)
      << "only images were dropped";
  EXPECT_EQ(gate->Done(), writes) << "nothing was written meanwhile";

  // The disk catches up with what is queued (nothing arrives meanwhile): what survived is
  // written, the newest images among it (the oldest were the ones dropped).
  const uint64_t queued = queue.stats().queued;
  gate->Grant(queued);
  writes += queued;
  ASSERT_TRUE(gate->WaitHeldAfter(writes));
  EXPECT_EQ(queue.stats().queued, 0u);

  // Throttled disk: three writes per round, eleven samples arriving per round.
  for (int round = 0; round < 30; ++round) {
    burst();
    gate->Grant(3);
    writes += 3;
    ASSERT_TRUE(gate->WaitHeldAfter(writes)) << "round " << round;
  }
  EXPECT_GT(queue.stats().dropped, stalled_drops) << "it kept dropping images";
  EXPECT_EQ(producer.controls_dropped, 0u) << "while images remained, no control sample went";

  // Stalled again, control samples only: once no image is left to drop, the incoming control
  // sample is the one dropped (and counted).
  for (int k = 0; k < 1000; ++k) {
    producer.Push(kControl[k % kControl.size()], kControlBytes);
    ASSERT_TRUE(gate->Held());
  }
  EXPECT_GT(producer.controls_dropped, 0u);
  EXPECT_EQ(queue.stats().queued_bulk, 0u);

  // The disk recovers: everything queued is written, then the metadata and the summary.
  gate->OpenFully();
  ASSERT_TRUE(writer.Stop(&error)) << error;

  const RecordQueueStats q = queue.stats();
  const RecordWriterStats w = writer.stats();
  const FileContents file = Read(path);
  EXPECT_EQ(file.error, "");
  EXPECT_FALSE(file.truncated);
  const RecordFileMetadata md = RecorderMetadata(file);
  std::fprintf(stderr, "offered %llu, written %llu, dropped %llu (images %llu of %llu, control %llu)\n",
               static_cast<unsigned long long>(producer.Total()),
               static_cast<unsigned long long>(file.total),
               static_cast<unsigned long long>(q.dropped),
               static_cast<unsigned long long>(q.dropped_by_topic.at(kImage)),
               static_cast<unsigned long long>(producer.offered.at(kImage)),
               static_cast<unsigned long long>(producer.controls_dropped));
  // Every drop counted, three ways: the queue, the file's metadata, pushed - written.
  EXPECT_EQ(q.dropped, md.dropped);
  EXPECT_EQ(md.dropped, md.dropped_since_start);
  EXPECT_EQ(producer.Total() - file.total, q.dropped);
  EXPECT_EQ(md.written, file.total);
  EXPECT_EQ(w.written, file.total);
  for (const std::string& topic : std::vector<std::string>{kImage, kControl[0], kControl[1], kControl[2]}) {
    SCOPED_TRACE(topic);
    const std::string channel = Describe(topic).channel_topic;
    const uint64_t queue_drops = q.dropped_by_topic.count(topic) ? q.dropped_by_topic.at(topic) : 0;
    const uint64_t in_file = file.by_topic.count(channel) ? file.by_topic.at(channel) : 0;
    EXPECT_EQ(md.dropped_by_topic.at(channel), queue_drops);
    EXPECT_EQ(md.written_by_topic.at(channel), in_file);
    EXPECT_EQ(producer.offered.at(topic) - in_file, queue_drops);
    // What was kept is in order, each sample once.
    const std::vector<uint32_t> seq =
        file.sequences.count(channel) ? file.sequences.at(channel) : std::vector<uint32_t>{};
    for (size_t i = 1; i < seq.size(); ++i) EXPECT_LT(seq[i - 1], seq[i]);
  }
  // The images that survived the stalled phase (20 pushed) are its newest ones, consecutive up
  // to the 20th: oldest first out.
  std::vector<uint32_t> images;
  for (const uint32_t k : file.sequences.at("/mav1/camera/image_raw")) {
    if (k <= 20) images.push_back(k);
  }
  ASSERT_FALSE(images.empty());
  for (size_t i = 0; i < images.size(); ++i) {
    EXPECT_EQ(images[i], 21 - images.size() + i);
  }
  // Control samples were only lost in the last phase: the first ones are all there, gap-free.
  const std::vector<uint32_t>& imu = file.sequences.at("/mav1/imu");
  for (uint32_t i = 0; i < 200; ++i) ASSERT_EQ(imu[i], i + 1);
  EXPECT_EQ(md.queue_max_bytes, kQueueBytes);
  EXPECT_GE(md.queue_high_water_bytes, kQueueBytes - kImageBytes);
  EXPECT_LE(md.queue_high_water_bytes, kQueueBytes);
  EXPECT_EQ(md.drop_policy, kDropPolicy);
  EXPECT_NE(md.bulk_types.find("sensor_msgs::msg::dds_::Image_"), std::string::npos);
  EXPECT_EQ(md.closed_by, "stop");

  // `info` shows the drops from the metadata.
  McapFileInfo info;
  ASSERT_TRUE(ReadMcapInfo(path, &info, &error)) << error;
  const std::string text = FormatMcapInfo(info);
  EXPECT_NE(text.find("drops:     " + std::to_string(q.dropped) + " while this file was written"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("/mav1/camera/image_raw " + std::to_string(q.dropped_by_topic.at(kImage))),
            std::string::npos)
      << text;
  std::filesystem::remove(path);
}

// Split files: each closed file carries the drops of its own time, the last the total.
TEST(RecordWriter, EachSplitFileCarriesItsOwnCounts) {
  const std::string stem = TempPath("split");
  auto gate = std::make_shared<Gate>();
  RecordQueue queue(64 * 1024);
  RecordWriterOptions o = GatedOptions(stem + ".mcap", gate);
  o.split_bytes = 20 * 1024;
  RecordWriter writer(&queue, o, Describe);
  Producer producer(&queue);
  gate->Grant(1);
  std::string error;
  ASSERT_TRUE(writer.Start(&error)) << error;
  ASSERT_TRUE(producer.Push(kControl[0], 100));
  ASSERT_TRUE(gate->WaitHeldAfter(1));
  // Five 30 kB images into a 64 kB queue while the disk is stalled: the first three go.
  for (int k = 0; k < 5; ++k) producer.Push(kImage, 30 * 1024);
  EXPECT_EQ(queue.stats().dropped, 3u);
  gate->OpenFully();
  for (int k = 0; k < 30; ++k) producer.Push(kControl[1], 100);
  ASSERT_TRUE(writer.Stop(&error)) << error;

  const RecordWriterStats w = writer.stats();
  ASSERT_GE(w.files.size(), 2u);
  uint64_t written = 0, dropped = 0;
  for (size_t i = 0; i < w.files.size(); ++i) {
    SCOPED_TRACE(w.files[i]);
    EXPECT_EQ(w.files[i], stem + "_" + std::to_string(i) + ".mcap");
    const FileContents f = Read(w.files[i]);
    EXPECT_FALSE(f.truncated);
    const RecordFileMetadata md = RecorderMetadata(f);
    EXPECT_EQ(md.file_index, i);
    EXPECT_EQ(md.closed_by, i + 1 < w.files.size() ? "split" : "stop");
    EXPECT_EQ(md.written, f.total);
    EXPECT_EQ(md.dropped, i == 0 ? 3u : 0u) << "the drops happened while file 0 was written";
    EXPECT_EQ(md.dropped_since_start, 3u);
    written += md.written;
    dropped += md.dropped;
    std::filesystem::remove(w.files[i]);
  }
  EXPECT_EQ(written, producer.Total() - 3);
  EXPECT_EQ(dropped, queue.stats().dropped);
}

TEST(RecordMetadata, RoundTripAndErrorsNameTheKey) {
  RecordFileMetadata m;
  m.file_index = 2;
  m.closed_by = "split";
  m.written = 7;
  m.dropped = 3;
  m.dropped_since_start = 5;
  m.written_by_topic = {{"/mav1/imu", 7}};
  m.dropped_by_topic = {{"/mav1/camera/image_raw", 3}};
  m.queue_max_bytes = 1 << 20;
  m.queue_high_water_bytes = 1000;
  m.bulk_types = "sensor_msgs::msg::dds_::Image_";
  const auto text = ToMetadata(m);
  EXPECT_EQ(text.at("dropped:/mav1/camera/image_raw"), "3");
  EXPECT_EQ(text.at("written:/mav1/camera/image_raw"), "0");
  EXPECT_EQ(text.at("dropped:/mav1/imu"), "0");
  EXPECT_EQ(text.at("version"), "1");
  RecordFileMetadata back;
  std::string error;
  ASSERT_TRUE(FromMetadata(text, &back, &error)) << error;
  EXPECT_EQ(back.file_index, 2u);
  EXPECT_EQ(back.closed_by, "split");
  EXPECT_EQ(back.written, 7u);
  EXPECT_EQ(back.dropped, 3u);
  EXPECT_EQ(back.dropped_since_start, 5u);
  EXPECT_EQ(back.dropped_by_topic.at("/mav1/camera/image_raw"), 3u);
  EXPECT_EQ(back.written_by_topic.at("/mav1/imu"), 7u);
  EXPECT_EQ(back.queue_max_bytes, 1u << 20);

  auto bad = [&](const std::string& key, const std::string& value) {
    auto t = text;
    if (value.empty()) {
      t.erase(key);
    } else {
      t[key] = value;
    }
    RecordFileMetadata out;
    std::string e;
    EXPECT_FALSE(FromMetadata(t, &out, &e)) << key;
    return e;
  };
  EXPECT_EQ(bad("dropped", "x"),
            "magpie_recorder metadata: key 'dropped': expected a non-negative integer, got 'x'");
  EXPECT_EQ(bad("written", ""), "magpie_recorder metadata: key 'written' missing");
  EXPECT_EQ(bad("version", "2"), "magpie_recorder metadata: key 'version': expected 1, got '2'");
  EXPECT_EQ(bad("closed_by", "crash"),
            "magpie_recorder metadata: key 'closed_by': expected stop or split, got 'crash'");
  EXPECT_EQ(bad("dropped:/mav1/camera/image_raw", "-1"),
            "magpie_recorder metadata: key 'dropped:/mav1/camera/image_raw': expected a "
            "non-negative integer, got '-1'");
  EXPECT_NE(bad("dropped:/mav1/imu", "1").find("expected them to add up to 'dropped' (3), got 4"),
            std::string::npos);
}

// `info` on a file cut before the recorder closed it (SIGKILL, power cut): drops unknown; on a
// file no recorder closed: drops unknown, saying so.
TEST(McapInfo, DropsAreUnknownWithoutTheRecorderMetadata) {
  const std::string path = TempPath("info.mcap");
  const std::string cut = TempPath("info_cut.mcap");
  {
    RecordQueue queue(1 << 20);
    RecordWriterOptions o;
    o.output = path;
    o.chunk_bytes = 1000;
    RecordWriter writer(&queue, o, Describe);
    std::string error;
    ASSERT_TRUE(writer.Start(&error)) << error;
    Producer producer(&queue);
    for (int k = 0; k < 100; ++k) producer.Push(kControl[0], 100);
    ASSERT_TRUE(writer.Stop(&error)) << error;
  }
  std::ifstream in(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  McapFileInfo info;
  std::string error;
  ASSERT_TRUE(ReadMcapInfo(path, &info, &error)) << error;
  EXPECT_NE(FormatMcapInfo(info).find("drops:     0 while this file was written (0 since the "
                                      "recording started)\n"),
            std::string::npos)
      << FormatMcapInfo(info);
  ASSERT_TRUE(ReadMcapInfo(cut, &info, &error)) << error;
  EXPECT_TRUE(info.truncated);
  EXPECT_GT(info.messages, 0u);
  EXPECT_NE(FormatMcapInfo(info).find("drops:     unknown (no magpie_recorder metadata: the file "
                                      "was cut before the recorder closed it)"),
            std::string::npos)
      << FormatMcapInfo(info);
  {
    McapWriter w;
    ASSERT_TRUE(w.Open(path, {}, &error)) << error;
    ASSERT_TRUE(w.Close(&error)) << error;
  }
  ASSERT_TRUE(ReadMcapInfo(path, &info, &error)) << error;
  EXPECT_NE(FormatMcapInfo(info).find("drops:     unknown (no magpie_recorder metadata: not "
                                      "closed by magpie's recorder)"),
            std::string::npos);
  std::filesystem::remove(path);
  std::filesystem::remove(cut);
}

}  // namespace
}  // namespace magpie::recording
