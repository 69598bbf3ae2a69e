#include "magpie/common/latest_by_key.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace magpie::common {
namespace {

TEST(LatestByKey, KeepsTheLatestPerKeyAndNeverMoreThanItsCapacity) {
  LatestByKey<int> t(3);
  EXPECT_TRUE(t.Put("mav1", 1, 10));
  EXPECT_TRUE(t.Put("mav1", 2, 11));
  EXPECT_TRUE(t.Put("mav2", 3, 12));
  EXPECT_TRUE(t.Put("mav3", 4, 13));
  EXPECT_EQ(t.size(), 3u);
  // A fourth key evicts the stalest (mav1 at 11).
  EXPECT_TRUE(t.Put("fake", 5, 14));
  EXPECT_EQ(t.size(), 3u);
  EXPECT_EQ(t.evicted(), 1u);
  std::vector<std::string> keys;
  t.ForEach([&](const std::string& k, int) { keys.push_back(k); });
  EXPECT_EQ(keys, (std::vector<std::string>{"fake", "mav2", "mav3"}));
  // A key older than every entry is dropped.
  EXPECT_FALSE(t.Put("old", 6, 1));
  EXPECT_EQ(t.dropped(), 1u);
  for (int i = 0; i < 100000; ++i) t.Put("flood" + std::to_string(i), i, 100 + i);
  EXPECT_EQ(t.size(), 3u);
}

}  // namespace
}  // namespace magpie::common
