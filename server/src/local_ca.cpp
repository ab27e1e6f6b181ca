#include "local_ca.hpp"

#include <openssl/bn.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>
#include <sys/stat.h>

#include <cstdio>
#include <memory>

#include "telerobot/error.hpp"

namespace telerobot::server {
namespace {

struct KeyFree {
  void operator()(EVP_PKEY* k) const { EVP_PKEY_free(k); }
};
struct CertFree {
  void operator()(X509* c) const { X509_free(c); }
};
using Key = std::unique_ptr<EVP_PKEY, KeyFree>;
using Cert = std::unique_ptr<X509, CertFree>;

[[noreturn]] void fail(const std::string& what) {
  throw Error(ErrorKind::internal, "certificate_failed", "cannot create the local certificate: " + what);
}

Key make_key() {
  Key k(EVP_EC_gen("P-256"));
  if (!k) fail("key generation");
  return k;
}

void add_ext(X509* cert, X509* issuer, int nid, const char* value) {
  X509V3_CTX ctx;
  X509V3_set_ctx(&ctx, issuer, cert, nullptr, nullptr, 0);
  X509_EXTENSION* ext = X509V3_EXT_nconf_nid(nullptr, &ctx, nid, value);
  if (!ext) fail(std::string("extension ") + value);
  X509_add_ext(cert, ext, -1);
  X509_EXTENSION_free(ext);
}

Cert make_cert(EVP_PKEY* key, const char* cn, X509* issuer, long days) {
  Cert c(X509_new());
  X509_set_version(c.get(), 2);
  BIGNUM* serial = BN_new();
  BN_rand(serial, 120, BN_RAND_TOP_ANY, BN_RAND_BOTTOM_ANY);
  BN_to_ASN1_INTEGER(serial, X509_get_serialNumber(c.get()));
  BN_free(serial);
  X509_gmtime_adj(X509_getm_notBefore(c.get()), -3600);
  X509_gmtime_adj(X509_getm_notAfter(c.get()), days * 86400L);
  X509_set_pubkey(c.get(), key);
  X509_NAME* name = X509_get_subject_name(c.get());
  X509_NAME_add_entry_by_txt(name, "O", MBSTRING_ASC, reinterpret_cast<const unsigned char*>("Telerobot"), -1,
                             -1, 0);
  X509_NAME_add_entry_by_txt(name, "CN", MBSTRING_ASC, reinterpret_cast<const unsigned char*>(cn), -1, -1, 0);
  X509_set_issuer_name(c.get(), issuer ? X509_get_subject_name(issuer) : name);
  return c;
}

void write_key(const std::filesystem::path& p, EVP_PKEY* key) {
  const mode_t old = umask(077);
  FILE* f = std::fopen(p.c_str(), "w");
  umask(old);
  if (!f || PEM_write_PrivateKey(f, key, nullptr, nullptr, 0, nullptr, nullptr) != 1)
    fail("writing " + p.string());
  std::fclose(f);
  std::filesystem::permissions(p, std::filesystem::perms::owner_read | std::filesystem::perms::owner_write);
}

void write_cert(const std::filesystem::path& p, X509* cert) {
  FILE* f = std::fopen(p.c_str(), "w");
  if (!f || PEM_write_X509(f, cert) != 1) fail("writing " + p.string());
  std::fclose(f);
}

bool is_ip(const std::string& a) {
  return !a.empty() && a.find_first_not_of("0123456789.:abcdefABCDEF") == std::string::npos &&
         (a.find('.') != std::string::npos || a.find(':') != std::string::npos);
}

}  // namespace

LocalCertificate ensure_local_certificate(const std::filesystem::path& dir, const std::string& bind_address) {
  LocalCertificate out{dir / "ca.crt", dir / "server.crt", dir / "server.key", false};
  if (std::filesystem::exists(out.ca_cert) && std::filesystem::exists(out.cert) &&
      std::filesystem::exists(out.key))
    return out;
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) fail("creating " + dir.string() + ": " + ec.message());

  Key ca_key = make_key();
  Cert ca = make_cert(ca_key.get(), "Telerobot local CA", nullptr, 3650);
  add_ext(ca.get(), ca.get(), NID_basic_constraints, "critical,CA:TRUE,pathlen:0");
  add_ext(ca.get(), ca.get(), NID_key_usage, "critical,keyCertSign,cRLSign");
  add_ext(ca.get(), ca.get(), NID_subject_key_identifier, "hash");
  if (X509_sign(ca.get(), ca_key.get(), EVP_sha256()) == 0) fail("signing the CA");

  Key key = make_key();
  Cert cert = make_cert(key.get(), "localhost", ca.get(), 825);
  std::string san = "DNS:localhost,IP:127.0.0.1,IP:::1";
  if (is_ip(bind_address) && bind_address != "0.0.0.0" && bind_address != "::" &&
      bind_address != "127.0.0.1" && bind_address != "::1")
    san += ",IP:" + bind_address;
  else if (!is_ip(bind_address) && bind_address != "localhost")
    san += ",DNS:" + bind_address;
  add_ext(cert.get(), ca.get(), NID_basic_constraints, "critical,CA:FALSE");
  add_ext(cert.get(), ca.get(), NID_key_usage, "critical,digitalSignature");
  add_ext(cert.get(), ca.get(), NID_ext_key_usage, "serverAuth");
  add_ext(cert.get(), ca.get(), NID_subject_alt_name, san.c_str());
  add_ext(cert.get(), ca.get(), NID_authority_key_identifier, "keyid");
  if (X509_sign(cert.get(), ca_key.get(), EVP_sha256()) == 0) fail("signing the server certificate");

  // The CA key is kept so the CA can sign a new server certificate (certs/README.md).
  write_key(dir / "ca.key", ca_key.get());
  write_cert(out.ca_cert, ca.get());
  write_key(out.key, key.get());
  write_cert(out.cert, cert.get());
  out.generated = true;
  return out;
}

}  // namespace telerobot::server
