#include "magpie/runtime/security.hpp"

#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <openssl/bio.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>

#include <cstdio>
#include <filesystem>
#include <ctime>
#include <fstream>
#include <memory>
#include <sstream>

namespace magpie::runtime {

namespace {

struct Free {
  void operator()(X509* p) const { X509_free(p); }
  void operator()(EVP_PKEY* p) const { EVP_PKEY_free(p); }
  void operator()(BIO* p) const { BIO_free(p); }
  void operator()(PKCS7* p) const { PKCS7_free(p); }
  void operator()(X509_STORE* p) const { X509_STORE_free(p); }
  void operator()(STACK_OF(X509)* p) const { sk_X509_free(p); }
};
template <class T>
using Owned = std::unique_ptr<T, Free>;

bool Readable(const std::string& path) { return std::ifstream(path).good(); }

Owned<X509> ReadCert(const std::string& path, std::string* error) {
  if (!Readable(path)) {
    *error = path + ": missing or unreadable (make the keystore with bringup/security/make_keystore.sh)";
    return nullptr;
  }
  Owned<BIO> bio(BIO_new_file(path.c_str(), "r"));
  Owned<X509> cert(bio ? PEM_read_bio_X509(bio.get(), nullptr, nullptr, nullptr) : nullptr);
  if (!cert) *error = path + ": not a PEM certificate";
  return cert;
}

std::string TimeText(const ASN1_TIME* t) {
  struct tm tm {};
  if (ASN1_TIME_to_tm(t, &tm) != 1) return "?";
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S UTC", &tm);
  return buf;
}

std::string CommonName(X509* cert) {
  char cn[256] = {0};
  X509_NAME_get_text_by_NID(X509_get_subject_name(cert), NID_commonName, cn, sizeof cn);
  return cn;
}

// The S/MIME file's content if it is signed by `ca` (the signer must be the CA itself, as
// make_keystore.sh and SROS2 sign); empty with `error` otherwise.
bool VerifySigned(const std::string& path, X509* ca, const std::string& ca_path, std::string* content,
                  std::string* error) {
  if (!Readable(path)) {
    *error = path + ": missing or unreadable";
    return false;
  }
  Owned<BIO> in(BIO_new_file(path.c_str(), "r"));
  BIO* detached = nullptr;
  Owned<PKCS7> p7(in ? SMIME_read_PKCS7(in.get(), &detached) : nullptr);
  Owned<BIO> data(detached);
  if (!p7) {
    *error = path + ": not an S/MIME signed file";
    return false;
  }
  Owned<STACK_OF(X509)> signers(sk_X509_new_null());
  sk_X509_push(signers.get(), ca);
  Owned<X509_STORE> store(X509_STORE_new());
  Owned<BIO> out(BIO_new(BIO_s_mem()));
  // NOINTERN: only the given CA may be the signer; NOVERIFY: the signer is the (self-signed) CA.
  if (PKCS7_verify(p7.get(), signers.get(), store.get(), data.get(), out.get(),
                   PKCS7_NOINTERN | PKCS7_NOVERIFY | PKCS7_TEXT) != 1) {
    *error = path + ": not signed by " + ca_path + " (signed by another keystore's CA, or changed after signing)";
    return false;
  }
  char* bytes = nullptr;
  const long n = BIO_get_mem_data(out.get(), &bytes);
  content->assign(bytes, static_cast<size_t>(n));
  return true;
}

// Fast DDS takes file:// URIs of absolute paths (a keystore given relative to the working
// directory, e.g. on a tool's command line, is made absolute here).
std::string FileUri(const std::string& path) { return "file://" + std::filesystem::absolute(path).string(); }

}  // namespace

bool CheckEnclave(const SecurityOptions& o, int64_t now_unix_s, std::string* error) {
  const std::string dir = o.EnclaveDir();
  if (o.enclave.empty()) {
    *error = "security: no enclave given (expected the name of a directory in " + o.keystore + "/enclaves)";
    return false;
  }
  if (!Readable(dir + "/cert.pem") && !Readable(dir + "/key.pem")) {
    *error = dir + ": no such enclave in keystore " + o.keystore +
             " (expected enclaves/" + o.enclave + "/ made by bringup/security/make_keystore.sh)";
    return false;
  }
  Owned<X509> id_ca = ReadCert(dir + "/identity_ca.cert.pem", error);
  if (!id_ca) return false;
  Owned<X509> perm_ca = ReadCert(dir + "/permissions_ca.cert.pem", error);
  if (!perm_ca) return false;
  Owned<X509> cert = ReadCert(dir + "/cert.pem", error);
  if (!cert) return false;
  const time_t now = static_cast<time_t>(now_unix_s);
  time_t t = now;
  if (X509_cmp_time(X509_get0_notBefore(cert.get()), &t) > 0) {
    *error = dir + "/cert.pem: not valid before " + TimeText(X509_get0_notBefore(cert.get()));
    return false;
  }
  if (X509_cmp_time(X509_get0_notAfter(cert.get()), &t) < 0) {
    *error = dir + "/cert.pem: expired on " + TimeText(X509_get0_notAfter(cert.get())) +
             " (make new keys: bringup/security/make_keystore.sh, docs/security.md \"Rotating keys\")";
    return false;
  }
  if (X509_cmp_time(X509_get0_notAfter(id_ca.get()), &t) < 0) {
    *error = dir + "/identity_ca.cert.pem: expired on " + TimeText(X509_get0_notAfter(id_ca.get()));
    return false;
  }
  {
    EVP_PKEY* ca_key = X509_get0_pubkey(id_ca.get());
    if (ca_key == nullptr || X509_verify(cert.get(), ca_key) != 1) {
      *error = dir + "/cert.pem: not signed by " + dir + "/identity_ca.cert.pem (a certificate of another keystore?)";
      return false;
    }
  }
  const std::string cn = CommonName(cert.get());
  if (cn != o.enclave) {
    *error = dir + "/cert.pem: subject CN=" + cn + ", expected CN=" + o.enclave +
             " (the certificate of another enclave?)";
    return false;
  }
  {
    const std::string key_path = dir + "/key.pem";
    if (!Readable(key_path)) {
      *error = key_path + ": missing or unreadable";
      return false;
    }
    Owned<BIO> bio(BIO_new_file(key_path.c_str(), "r"));
    Owned<EVP_PKEY> key(bio ? PEM_read_bio_PrivateKey(bio.get(), nullptr, nullptr, nullptr) : nullptr);
    if (!key) {
      *error = key_path + ": not a PEM private key";
      return false;
    }
    if (X509_check_private_key(cert.get(), key.get()) != 1) {
      *error = key_path + ": is not the key of " + dir + "/cert.pem";
      return false;
    }
  }
  std::string text;
  if (!VerifySigned(dir + "/governance.p7s", perm_ca.get(), dir + "/permissions_ca.cert.pem", &text, error)) {
    return false;
  }
  if (!VerifySigned(dir + "/permissions.p7s", perm_ca.get(), dir + "/permissions_ca.cert.pem", &text, error)) {
    return false;
  }
  if (text.find("<subject_name>CN=" + o.enclave + "</subject_name>") == std::string::npos) {
    *error = dir + "/permissions.p7s: grants nothing to CN=" + o.enclave + " (the permissions of another enclave?)";
    return false;
  }
  return true;
}

std::array<uint8_t, 6> AuthenticatedPrefix(const std::string& enclave) {
  std::array<uint8_t, 6> out{};
  X509_NAME* name = X509_NAME_new();
  // As `openssl req -subj /CN=<name>` writes it (UTF8String), which make_keystore.sh uses.
  X509_NAME_add_entry_by_txt(name, "CN", MBSTRING_UTF8, reinterpret_cast<const unsigned char*>(enclave.c_str()), -1,
                             -1, 0);
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  if (X509_NAME_digest(name, EVP_sha256(), md, &length) == 1 && length >= 6) {
    out[0] = static_cast<uint8_t>(0x80 | (md[0] >> 1));
    for (int i = 1; i < 6; ++i) out[i] = static_cast<uint8_t>((md[i - 1] << 7) | (md[i] >> 1));
  }
  X509_NAME_free(name);
  return out;
}

void ApplySecurity(const SecurityOptions& o, eprosima::fastdds::dds::DomainParticipantQos* qos) {
  const std::string dir = o.EnclaveDir();
  auto& p = qos->properties().properties();
  p.emplace_back("dds.sec.auth.plugin", "builtin.PKI-DH");
  p.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_ca", FileUri(dir + "/identity_ca.cert.pem"));
  p.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_certificate", FileUri(dir + "/cert.pem"));
  p.emplace_back("dds.sec.auth.builtin.PKI-DH.private_key", FileUri(dir + "/key.pem"));
  p.emplace_back("dds.sec.access.plugin", "builtin.Access-Permissions");
  p.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions_ca", FileUri(dir + "/permissions_ca.cert.pem"));
  p.emplace_back("dds.sec.access.builtin.Access-Permissions.governance", FileUri(dir + "/governance.p7s"));
  p.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions", FileUri(dir + "/permissions.p7s"));
  p.emplace_back("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
}

}  // namespace magpie::runtime
