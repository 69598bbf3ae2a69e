// DDS Security for a participant (Fast DDS builtin plugins: PKI-DH authentication,
// Access-Permissions, AES-GCM-GMAC), from a team keystore in the SROS2 layout made by
// bringup/security/make_keystore.sh (docs/security.md "Keystore"):
//   <keystore>/enclaves/<enclave>/{cert,key,identity_ca.cert,permissions_ca.cert}.pem,
//   governance.p7s, permissions.p7s
// Fast DDS itself only says that a participant could not be created; CheckEnclave says which
// file is wrong and how, before Fast DDS sees them.
#pragma once

#include <array>
#include <cstdint>
#include <string>

namespace eprosima::fastdds::dds {
class DomainParticipantQos;
}

namespace magpie::runtime {

struct SecurityOptions {
  std::string keystore;  // directory; empty: security off
  std::string enclave;   // enclaves/<enclave>/ in it, e.g. "mav1"
  bool enabled() const { return !keystore.empty(); }
  std::string EnclaveDir() const { return keystore + "/enclaves/" + enclave; }
};

// Checks the enclave's files at `now_unix_s`: each present and readable; the certificates
// parse; the identity is valid now, signed by the enclave's identity CA, its subject CN is the
// enclave's name, and key.pem is its key; governance.p7s and permissions.p7s are S/MIME signed
// by the permissions CA; permissions.xml's grant names the same subject. False with `error`
// naming the file: "<dir>/cert.pem: expired on 2027-12-22 10:00:00 UTC",
// "<dir>/cert.pem: not signed by <dir>/identity_ca.cert.pem (a certificate of another keystore?)",
// "<dir>/key.pem: is not the key of <dir>/cert.pem".
bool CheckEnclave(const SecurityOptions& options, int64_t now_unix_s, std::string* error);

// The first 6 bytes of the GUID prefix of a participant authenticated as CN=<enclave>: DDS
// Security derives them from the certificate's subject (SHA-256 of its DER name, shifted under a
// leading 1 bit) and the handshake refuses a participant whose GUID does not come from its
// certificate. So a sample's writer GUID says which enclave sent it, beyond doubt.
std::array<uint8_t, 6> AuthenticatedPrefix(const std::string& enclave);

// Sets the properties that turn the builtin security plugins on for the enclave.
void ApplySecurity(const SecurityOptions& options, eprosima::fastdds::dds::DomainParticipantQos* qos);

}  // namespace magpie::runtime
