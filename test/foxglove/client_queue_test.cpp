// The per-client outgoing queue (magpie/foxglove/client_queue.hpp): order, the two limits, the
// drop policy (oldest of the same channel first, else oldest overall; a frame bigger than the
// byte limit drops itself), per-channel drop counts, the control lane, and many pushing threads
// against one popping thread.
#include <atomic>
#include <cstdint>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "magpie/foxglove/client_queue.hpp"

namespace magpie::foxglove {
namespace {

// A frame naming its channel and sequence, `size` bytes long.
std::string Frame(uint32_t channel, uint32_t seq, size_t size = 16) {
  std::string s = std::to_string(channel) + ":" + std::to_string(seq);
  s.resize(size, '.');
  return s;
}

std::vector<std::string> Drain(ClientQueue* q) {
  std::vector<std::string> out;
  QueuedFrame f;
  while (q->Pop(&f)) out.push_back(f.data.substr(0, f.data.find('.')));
  return out;
}

TEST(FoxgloveClientQueue, PopsInPushOrderControlFirst) {
  ClientQueue q(1 << 20, 100);
  EXPECT_EQ(q.Push(1, Frame(1, 0)), 0u);
  EXPECT_EQ(q.Push(2, Frame(2, 0)), 0u);
  EXPECT_TRUE(q.PushControl("{\"op\":\"advertise\"}"));
  EXPECT_EQ(q.Push(1, Frame(1, 1)), 0u);
  EXPECT_EQ(q.messages(), 3u);
  EXPECT_EQ(q.bytes(), 48u);
  EXPECT_EQ(q.control_messages(), 1u);
  QueuedFrame f;
  ASSERT_TRUE(q.Pop(&f));
  EXPECT_TRUE(f.control);
  EXPECT_FALSE(f.binary);
  EXPECT_EQ(f.data, "{\"op\":\"advertise\"}");
  EXPECT_EQ(Drain(&q), (std::vector<std::string>{"1:0", "2:0", "1:1"}));
  EXPECT_EQ(q.messages(), 0u);
  EXPECT_EQ(q.bytes(), 0u);
  EXPECT_FALSE(q.Pop(&f));
  EXPECT_EQ(q.dropped(), 0u);
}

TEST(FoxgloveClientQueue, MessageLimitDropsTheOldestOfTheSameChannelFirst) {
  ClientQueue q(1 << 20, 4);
  q.Push(1, Frame(1, 0));
  q.Push(2, Frame(2, 0));
  q.Push(1, Frame(1, 1));
  q.Push(2, Frame(2, 1));
  EXPECT_EQ(q.Push(2, Frame(2, 2)), 1u);  // full: channel 2's oldest goes, channel 1 keeps both
  EXPECT_EQ(q.Push(1, Frame(1, 2)), 1u);
  EXPECT_EQ(q.messages(), 4u);
  EXPECT_EQ(q.dropped(), 2u);
  EXPECT_EQ(q.dropped_by_channel(), (std::map<uint32_t, uint64_t>{{1, 1}, {2, 1}}));
  EXPECT_EQ(Drain(&q), (std::vector<std::string>{"1:1", "2:1", "2:2", "1:2"}));
}

TEST(FoxgloveClientQueue, ANewChannelDropsTheOldestOverall) {
  ClientQueue q(1 << 20, 3);
  q.Push(1, Frame(1, 0));
  q.Push(2, Frame(2, 0));
  q.Push(1, Frame(1, 1));
  EXPECT_EQ(q.Push(3, Frame(3, 0)), 1u);  // channel 3 has nothing queued: oldest overall (1:0)
  EXPECT_EQ(q.dropped_by_channel(), (std::map<uint32_t, uint64_t>{{1, 1}}));
  EXPECT_EQ(Drain(&q), (std::vector<std::string>{"2:0", "1:1", "3:0"}));
}

TEST(FoxgloveClientQueue, ByteLimitDropsAsManyAsNeeded) {
  ClientQueue q(100, 1000);
  for (uint32_t i = 0; i < 5; ++i) q.Push(1, Frame(1, i, 20));  // 100 bytes: full
  q.Push(2, Frame(2, 0, 10));                                   // drops 1:0 (oldest overall)
  EXPECT_EQ(q.bytes(), 90u);
  EXPECT_EQ(q.Push(1, Frame(1, 5, 50)), 2u);  // needs 40 more: channel 1's two oldest go
  EXPECT_EQ(q.bytes(), 100u);
  EXPECT_EQ(q.dropped_by_channel(), (std::map<uint32_t, uint64_t>{{1, 3}}));
  EXPECT_EQ(Drain(&q), (std::vector<std::string>{"1:3", "1:4", "2:0", "1:5"}));
}

TEST(FoxgloveClientQueue, AFrameLargerThanTheByteLimitDropsItself) {
  ClientQueue q(100, 10);
  q.Push(1, Frame(1, 0, 60));
  EXPECT_EQ(q.Push(2, Frame(2, 0, 101)), 1u);
  EXPECT_EQ(q.messages(), 1u);  // what was queued stays
  EXPECT_EQ(q.dropped_by_channel(), (std::map<uint32_t, uint64_t>{{2, 1}}));
  EXPECT_EQ(q.Push(3, Frame(3, 0, 100)), 1u);  // exactly the limit fits, after dropping 1:0
  EXPECT_EQ(Drain(&q), (std::vector<std::string>{"3:0"}));
}

TEST(FoxgloveClientQueue, DiscardChannelIsNotADrop) {
  ClientQueue q(1 << 20, 100);
  q.Push(1, Frame(1, 0));
  q.Push(2, Frame(2, 0));
  q.Push(1, Frame(1, 1));
  EXPECT_EQ(q.DiscardChannel(1), 2u);
  EXPECT_EQ(q.DiscardChannel(7), 0u);
  EXPECT_EQ(q.bytes(), 16u);
  EXPECT_EQ(q.dropped(), 0u);
  q.Push(1, Frame(1, 2));
  EXPECT_EQ(Drain(&q), (std::vector<std::string>{"2:0", "1:2"}));
}

TEST(FoxgloveClientQueue, ControlLaneIsNeverDroppedButBounded) {
  ClientQueue q(1000, 2, 30, 3);
  q.Push(1, Frame(1, 0));
  q.Push(1, Frame(1, 1));
  EXPECT_TRUE(q.PushControl(std::string(10, 'a')));
  EXPECT_TRUE(q.PushControl(std::string(10, 'b')));
  EXPECT_FALSE(q.PushControl(std::string(11, 'c')));  // 31 bytes > 30
  EXPECT_TRUE(q.PushControl(std::string(10, 'c')));
  EXPECT_FALSE(q.PushControl("d"));  // 4 messages > 3
  q.Push(1, Frame(1, 2));            // data drops never touch control frames
  EXPECT_EQ(q.control_messages(), 3u);
  EXPECT_EQ(q.dropped(), 1u);
  QueuedFrame f;
  for (const char c : {'a', 'b', 'c'}) {
    ASSERT_TRUE(q.Pop(&f));
    EXPECT_EQ(f.data, std::string(10, c));
  }
  EXPECT_EQ(Drain(&q), (std::vector<std::string>{"1:1", "1:2"}));
  EXPECT_TRUE(q.PushControl(std::string(30, 'e')));  // room again
  q.Clear();
  EXPECT_FALSE(q.Pop(&f));
}

TEST(FoxgloveClientQueue, ZeroMessageLimitDropsEverything) {
  ClientQueue q(1000, 0, 1000, 10);
  EXPECT_EQ(q.Push(1, Frame(1, 0)), 1u);
  EXPECT_EQ(q.messages(), 0u);
  EXPECT_TRUE(q.PushControl("x"));
}

// Producers push numbered frames on their own channels while the consumer pops: nothing is lost
// or duplicated (pushed = popped + dropped), each channel pops in order, and the limits hold.
TEST(FoxgloveClientQueue, ManyProducersOneConsumer) {
  constexpr int kProducers = 4;
  constexpr uint32_t kPerProducer = 20000;
  constexpr size_t kMaxMessages = 64;
  constexpr size_t kMaxBytes = 64 * 24;
  ClientQueue q(kMaxBytes, kMaxMessages);
  std::atomic<int> done{0};
  std::atomic<uint64_t> dropped_by_push{0};
  std::vector<std::thread> producers;
  for (int p = 0; p < kProducers; ++p) {
    producers.emplace_back([&, p] {
      for (uint32_t i = 0; i < kPerProducer; ++i) {
        dropped_by_push += q.Push(static_cast<uint32_t>(p + 1),
                                  Frame(static_cast<uint32_t>(p + 1), i, 8 + i % 17));
      }
      ++done;
    });
  }
  std::map<uint32_t, int64_t> last;
  uint64_t popped = 0;
  bool in_order = true;
  bool within_limits = true;
  QueuedFrame f;
  for (;;) {
    const bool finished = done.load() == kProducers;  // read before the pop that may fail
    if (q.Pop(&f)) {
      ++popped;
      const uint32_t seq = static_cast<uint32_t>(std::stoul(f.data.substr(f.data.find(':') + 1)));
      const auto it = last.find(f.channel);
      if (it != last.end() && static_cast<int64_t>(seq) <= it->second) in_order = false;
      last[f.channel] = seq;
      if (q.messages() > kMaxMessages || q.bytes() > kMaxBytes) within_limits = false;
    } else if (finished) {
      break;
    }
  }
  for (auto& t : producers) t.join();
  EXPECT_TRUE(in_order);
  EXPECT_TRUE(within_limits);
  EXPECT_EQ(popped + q.dropped(), uint64_t{kProducers} * kPerProducer);
  EXPECT_EQ(dropped_by_push.load(), q.dropped());
  uint64_t sum = 0;
  for (const auto& [channel, n] : q.dropped_by_channel()) sum += n;
  EXPECT_EQ(sum, q.dropped());
}

}  // namespace
}  // namespace magpie::foxglove
