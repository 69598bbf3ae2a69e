// Strict command-line values (magpie/common/cli.hpp): the whole text is the number, finite and in
// range, or it is refused.
#include "magpie/common/cli.hpp"

#include <gtest/gtest.h>

namespace magpie::common {
namespace {

TEST(CliArgs, NumbersMustBeWholeFiniteAndInRange) {
  double d = -1;
  EXPECT_TRUE(ParseDoubleArg("2.5", 0, 10, &d));
  EXPECT_EQ(d, 2.5);
  EXPECT_TRUE(ParseDoubleArg("1e3", 0, 1e6, &d));
  EXPECT_EQ(d, 1000.0);
  for (const char* bad : {"", "abc", "2.5s", " ", "nan", "inf", "1e400", "1e12"}) {
    d = -1;
    EXPECT_FALSE(ParseDoubleArg(bad, 0, 1e6, &d)) << bad;
    EXPECT_EQ(d, -1) << "untouched on refusal: " << bad;
  }
  EXPECT_FALSE(ParseDoubleArg("-0.5", 0, 1, &d));
  long long i = -1;
  EXPECT_TRUE(ParseIntArg("232", 0, 232, &i));
  EXPECT_EQ(i, 232);
  for (const char* bad : {"", "abc", "233", "-1", "12x", "1.5", "99999999999999999999"}) {
    EXPECT_FALSE(ParseIntArg(bad, 0, 232, &i)) << bad;
  }
  EXPECT_EQ(i, 232);
}

}  // namespace
}  // namespace magpie::common
