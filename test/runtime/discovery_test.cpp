// Discovery modes (magpie/runtime/discovery.hpp): the profile of each mode and the QoS XML with a
// deployment's addresses. The live check of each mode is the network-namespace mission
// (test/netns: NetnsMission.*).
#include "magpie/runtime/discovery.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "test_util.hpp"

namespace magpie::runtime {
namespace {

std::string ShippedXml() {
  std::ifstream in(testing::QosFile());
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(Discovery, EachModeNamesItsProfile) {
  DiscoveryMode m;
  ASSERT_TRUE(ParseDiscoveryMode("simple", &m));
  EXPECT_STREQ(DiscoveryProfile(m), "magpie_participant");
  ASSERT_TRUE(ParseDiscoveryMode("peers", &m));
  EXPECT_STREQ(DiscoveryProfile(m), "magpie_participant_unicast");
  ASSERT_TRUE(ParseDiscoveryMode("server", &m));
  EXPECT_STREQ(DiscoveryProfile(m), "magpie_participant_client");
  EXPECT_STREQ(DiscoveryModeName(m), "server");
  EXPECT_FALSE(ParseDiscoveryMode("SIMPLE", &m));
  EXPECT_FALSE(ParseDiscoveryMode("", &m));
}

TEST(Discovery, Ipv4AddressesOnly) {
  for (const char* ok : {"127.0.0.1", "10.77.3.11", "0.0.0.0", "255.255.255.255"}) {
    EXPECT_TRUE(IsIpv4(ok)) << ok;
  }
  for (const char* bad : {"", "1.2.3", "1.2.3.4.5", "256.1.1.1", "1.2.3.", ".1.2.3", "a.b.c.d",
                          "1..2.3", "1.2.3.4 ", "1234.1.1.1", "localhost"}) {
    EXPECT_FALSE(IsIpv4(bad)) << bad;
  }
}

// The shipped XML with three peers and a server: exactly those locators in the two profiles,
// every other line unchanged.
TEST(Discovery, TheShippedXmlGetsTheDeploymentsAddresses) {
  const std::string xml = ShippedXml();
  ASSERT_FALSE(xml.empty());
  DiscoveryAddresses a;
  a.peers = {"10.0.0.11", "10.0.0.12", "10.0.0.13"};
  a.server_address = "10.0.0.11";
  a.server_port = 11820;
  std::string out, error;
  ASSERT_TRUE(WithDiscoveryAddresses(xml, a, &out, &error)) << error;
  for (const auto& p : a.peers) {
    EXPECT_NE(out.find("<address>" + p + "</address></udpv4></locator>"), std::string::npos) << p;
  }
  EXPECT_NE(out.find("<address>10.0.0.11</address><port>11820</port>"), std::string::npos);
  EXPECT_EQ(out.find("<port>11811</port>"), std::string::npos);  // the shipped server locator is gone
  const size_t unicast = out.find("profile_name=\"magpie_participant_unicast\"");
  const size_t client = out.find("profile_name=\"magpie_participant_client\"");
  ASSERT_NE(unicast, std::string::npos);
  ASSERT_NE(client, std::string::npos);
  EXPECT_GT(out.find("10.0.0.13"), unicast);
  EXPECT_LT(out.find("10.0.0.13"), client);
  // Outside the two lists nothing changed.
  auto strip = [](std::string x, const std::string& open, const std::string& close) {
    for (size_t i = x.find(open); i != std::string::npos; i = x.find(open, i + open.size())) {
      const size_t b = x.find(close, i);
      x.erase(i + open.size(), b - i - open.size());
    }
    return x;
  };
  auto skeleton = [&](const std::string& x) {
    return strip(strip(x, "<initialPeersList>", "</initialPeersList>"),
                 "<metatrafficUnicastLocatorList>", "</metatrafficUnicastLocatorList>");
  };
  EXPECT_EQ(skeleton(out), skeleton(xml));
}

TEST(Discovery, BadAddressesAndMissingProfilesNameWhatIsWrong) {
  const std::string xml = ShippedXml();
  std::string out, error;
  DiscoveryAddresses a;
  a.peers = {"10.0.0.1", "mav2"};
  EXPECT_FALSE(WithDiscoveryAddresses(xml, a, &out, &error));
  EXPECT_NE(error.find("'mav2' is not an IPv4 address"), std::string::npos) << error;
  a = DiscoveryAddresses();
  a.peers.clear();
  EXPECT_FALSE(WithDiscoveryAddresses(xml, a, &out, &error));
  EXPECT_NE(error.find("at least one"), std::string::npos) << error;
  a = DiscoveryAddresses();
  a.server_port = 0;
  EXPECT_FALSE(WithDiscoveryAddresses(xml, a, &out, &error));
  EXPECT_NE(error.find("port 0"), std::string::npos) << error;
  a = DiscoveryAddresses();
  EXPECT_FALSE(WithDiscoveryAddresses("<profiles/>", a, &out, &error));
  EXPECT_NE(error.find("magpie_participant_unicast"), std::string::npos) << error;
}

}  // namespace
}  // namespace magpie::runtime
