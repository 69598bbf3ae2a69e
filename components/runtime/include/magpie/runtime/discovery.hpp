// Discovery modes of a deployment (docs/qos.md "Discovery"): which participant profile of the
// QoS XML each mode uses, and that XML with the deployment's own addresses filled in.
//   simple  multicast SPDP (magpie_participant; the default)
//   peers   unicast initial peers (magpie_participant_unicast): WiFi that drops multicast
//   server  a Discovery Server client (magpie_participant_client) of `fast-discovery-server -i 0`
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace magpie::runtime {

enum class DiscoveryMode { kSimple, kPeers, kServer };

// "simple", "peers" or "server"; false for anything else.
bool ParseDiscoveryMode(const std::string& text, DiscoveryMode* mode);
const char* DiscoveryModeName(DiscoveryMode mode);
// The participant profile of bringup/qos_profiles.xml for the mode.
const char* DiscoveryProfile(DiscoveryMode mode);

struct DiscoveryAddresses {
  std::vector<std::string> peers = {"127.0.0.1"};  // IPv4, every host of the team (peers mode)
  std::string server_address = "127.0.0.1";        // IPv4 of the Discovery Server (server mode)
  uint16_t server_port = 11811;                    // its UDP port, 1..65535
};

// Parses "A.B.C.D" (each part 0..255); false otherwise.
bool IsIpv4(const std::string& text);

// The QoS XML `xml` (bringup/qos_profiles.xml's text) with magpie_participant_unicast's
// initialPeersList set to addresses.peers and magpie_participant_client's server locator to
// server_address:server_port; everything else unchanged. false and *error (naming the profile
// or the address) when a profile or its block is missing, or an address is not IPv4.
bool WithDiscoveryAddresses(const std::string& xml, const DiscoveryAddresses& addresses,
                            std::string* out, std::string* error);

}  // namespace magpie::runtime
