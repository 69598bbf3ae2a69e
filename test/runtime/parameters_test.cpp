#include "magpie/runtime/parameters.hpp"

#include <gtest/gtest.h>

namespace magpie::runtime {
namespace {

GivenParameters Given(const std::string& key, const std::string& scalar) {
  GivenValue g;
  g.scalar = scalar;
  g.origin = "mav1.yaml:7: components.talker.parameters." + key;
  return {{key, g}};
}

GivenParameters GivenList(const std::string& key, std::vector<std::string> items) {
  GivenValue g;
  g.is_sequence = true;
  g.sequence = std::move(items);
  g.origin = "mav1.yaml:8: components.talker.parameters." + key;
  return {{key, g}};
}

TEST(Parameters, DefaultsWhenNotGiven) {
  Parameters p;
  EXPECT_DOUBLE_EQ(p.Declare<double>("rate_hz", 10.0, {"rate", "Hz", 0.1, 100.0, {}}), 10.0);
  EXPECT_EQ(p.Declare<int64_t>("depth", 3), 3);
  EXPECT_EQ(p.Declare<int>("count", 4), 4);
  EXPECT_EQ(p.Declare<std::string>("name", "x"), "x");
  EXPECT_TRUE(p.Declare<bool>("flag", true));
  ASSERT_EQ(p.declared().size(), 5u);
  EXPECT_FALSE(p.declared()[0].from_config);
}

TEST(Parameters, ParsesGivenValuesOfEachType) {
  EXPECT_DOUBLE_EQ(Parameters(Given("a", "2.5")).Declare<double>("a", 1.0), 2.5);
  EXPECT_DOUBLE_EQ(Parameters(Given("a", "3")).Declare<double>("a", 1.0), 3.0);
  EXPECT_EQ(Parameters(Given("a", "-12")).Declare<int64_t>("a", 1), -12);
  EXPECT_FALSE(Parameters(Given("a", "false")).Declare<bool>("a", true));
  EXPECT_EQ(Parameters(Given("a", "hello")).Declare<std::string>("a", ""), "hello");
  EXPECT_EQ(Parameters(GivenList("a", {"1", "2.5"})).Declare<std::vector<double>>("a", {}),
            (std::vector<double>{1.0, 2.5}));
  EXPECT_EQ(Parameters(GivenList("a", {"mav1", "mav2"}))
                .Declare<std::vector<std::string>>("a", {}),
            (std::vector<std::string>{"mav1", "mav2"}));
}

TEST(Parameters, WrongTypeNamesFileKeyAndExpectation) {
  Parameters p(Given("rate_hz", "fast"));
  try {
    p.Declare<double>("rate_hz", 10.0, {"rate", "Hz", 0.1, 100.0, {}});
    FAIL() << "no error";
  } catch (const ParameterError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("mav1.yaml:7"), std::string::npos) << m;
    EXPECT_NE(m.find("components.talker.parameters.rate_hz"), std::string::npos) << m;
    EXPECT_NE(m.find("expected a number in [0.1, 100] Hz"), std::string::npos) << m;
    EXPECT_NE(m.find("'fast'"), std::string::npos) << m;
  }
  EXPECT_THROW(Parameters(Given("n", "2.5")).Declare<int64_t>("n", 1), ParameterError);
  EXPECT_THROW(Parameters(Given("b", "yes please")).Declare<bool>("b", true), ParameterError);
  EXPECT_THROW(Parameters(GivenList("d", {"1"})).Declare<double>("d", 1.0), ParameterError);
  EXPECT_THROW(Parameters(Given("l", "1")).Declare<std::vector<double>>("l", {}),
               ParameterError);
  EXPECT_THROW(Parameters(GivenList("l", {"1", "x"})).Declare<std::vector<double>>("l", {}),
               ParameterError);
  EXPECT_THROW(Parameters(Given("d", "nan")).Declare<double>("d", 1.0), ParameterError);
}

TEST(Parameters, RangeAndChoicesAreValidated) {
  EXPECT_THROW(Parameters(Given("r", "1000")).Declare<double>("r", 1.0, {"", "Hz", 0.1, 100.0, {}}),
               ParameterError);
  EXPECT_THROW(Parameters(Given("r", "-1")).Declare<int64_t>("r", 1, {"", "", 0.0, {}, {}}),
               ParameterError);
  EXPECT_THROW(
      Parameters(Given("q", "fancy")).Declare<std::string>("q", "sensor", {"", "", {}, {}, {"sensor", "state"}}),
      ParameterError);
  // A bad default is a programming error and is caught the same way.
  EXPECT_THROW(Parameters().Declare<double>("r", 1000.0, {"", "Hz", 0.1, 100.0, {}}),
               ParameterError);
  EXPECT_EQ(Parameters(Given("q", "state"))
                .Declare<std::string>("q", "sensor", {"", "", {}, {}, {"sensor", "state"}}),
            "state");
}

TEST(Parameters, ReportsUnusedAndDuplicateDeclarations) {
  Parameters p(Given("typo_hz", "3"));
  p.Declare<double>("rate_hz", 1.0);
  ASSERT_EQ(p.UnusedOrigins().size(), 1u);
  EXPECT_NE(p.UnusedOrigins()[0].find("typo_hz"), std::string::npos);
  EXPECT_THROW(p.Declare<double>("rate_hz", 1.0), ParameterError);
}

}  // namespace
}  // namespace magpie::runtime
