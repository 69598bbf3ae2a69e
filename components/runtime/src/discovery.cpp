#include "magpie/runtime/discovery.hpp"

#include <sstream>

namespace magpie::runtime {

bool ParseDiscoveryMode(const std::string& text, DiscoveryMode* mode) {
  if (text == "simple") {
    *mode = DiscoveryMode::kSimple;
  } else if (text == "peers") {
    *mode = DiscoveryMode::kPeers;
  } else if (text == "server") {
    *mode = DiscoveryMode::kServer;
  } else {
    return false;
  }
  return true;
}

const char* DiscoveryModeName(DiscoveryMode mode) {
  switch (mode) {
    case DiscoveryMode::kSimple: return "simple";
    case DiscoveryMode::kPeers: return "peers";
    case DiscoveryMode::kServer: return "server";
  }
  return "?";
}

const char* DiscoveryProfile(DiscoveryMode mode) {
  switch (mode) {
    case DiscoveryMode::kSimple: return "magpie_participant";
    case DiscoveryMode::kPeers: return "magpie_participant_unicast";
    case DiscoveryMode::kServer: return "magpie_participant_client";
  }
  return "magpie_participant";
}

bool IsIpv4(const std::string& text) {
  int parts = 0;
  size_t i = 0;
  while (i <= text.size()) {
    size_t j = i;
    int value = 0;
    while (j < text.size() && text[j] >= '0' && text[j] <= '9' && j - i < 3) {
      value = value * 10 + (text[j] - '0');
      ++j;
    }
    if (j == i || value > 255) return false;
    ++parts;
    if (j == text.size()) return parts == 4;
    if (text[j] != '.' || parts == 4) return false;
    i = j + 1;
  }
  return false;
}

namespace {

// Replaces the text between `open` and `close` (both kept) inside the participant profile
// `profile` of `xml`.
bool ReplaceInProfile(std::string* xml, const std::string& profile, const std::string& open,
                      const std::string& close, const std::string& inner, std::string* error) {
  const std::string tag = "<participant profile_name=\"" + profile + "\"";
  const size_t p = xml->find(tag);
  if (p == std::string::npos) {
    *error = "QoS XML: no participant profile '" + profile + "'";
    return false;
  }
  const size_t end = xml->find("</participant>", p);
  const size_t a = xml->find(open, p);
  const size_t b = a == std::string::npos ? a : xml->find(close, a);
  if (end == std::string::npos || a == std::string::npos || b == std::string::npos || b > end) {
    *error = "QoS XML: participant profile '" + profile + "' has no " + open + " ... " + close;
    return false;
  }
  xml->replace(a + open.size(), b - a - open.size(), inner);
  return true;
}

}  // namespace

bool WithDiscoveryAddresses(const std::string& xml, const DiscoveryAddresses& addresses,
                            std::string* out, std::string* error) {
  if (addresses.peers.empty()) {
    *error = "discovery peers: expected at least one IPv4 address";
    return false;
  }
  std::ostringstream peers;
  peers << "\n";
  for (const auto& a : addresses.peers) {
    if (!IsIpv4(a)) {
      *error = "discovery peers: '" + a + "' is not an IPv4 address (A.B.C.D)";
      return false;
    }
    peers << "            <locator><udpv4><address>" << a << "</address></udpv4></locator>\n";
  }
  peers << "          ";
  if (!IsIpv4(addresses.server_address)) {
    *error = "discovery server: '" + addresses.server_address + "' is not an IPv4 address (A.B.C.D)";
    return false;
  }
  if (addresses.server_port == 0) {
    *error = "discovery server: port 0, expected 1..65535";
    return false;
  }
  std::ostringstream server;
  server << "\n                  <locator><udpv4><address>" << addresses.server_address
         << "</address><port>" << addresses.server_port << "</port></udpv4></locator>\n"
         << "                ";
  std::string x = xml;
  if (!ReplaceInProfile(&x, DiscoveryProfile(DiscoveryMode::kPeers), "<initialPeersList>",
                        "</initialPeersList>", peers.str(), error) ||
      !ReplaceInProfile(&x, DiscoveryProfile(DiscoveryMode::kServer),
                        "<metatrafficUnicastLocatorList>", "</metatrafficUnicastLocatorList>",
                        server.str(), error)) {
    return false;
  }
  *out = std::move(x);
  return true;
}

}  // namespace magpie::runtime
