#include "tls.hpp"

#include <openssl/ssl.h>

#include "telerobot/error.hpp"

namespace telerobot::server {
namespace {
// https://ssl-config.mozilla.org/ "intermediate" (v5.7): TLS 1.2 suites; TLS 1.3 uses its defaults.
constexpr const char* kTls12Ciphers =
    "ECDHE-ECDSA-AES128-GCM-SHA256:ECDHE-RSA-AES128-GCM-SHA256:ECDHE-ECDSA-AES256-GCM-SHA384:"
    "ECDHE-RSA-AES256-GCM-SHA384:ECDHE-ECDSA-CHACHA20-POLY1305:ECDHE-RSA-CHACHA20-POLY1305:"
    "DHE-RSA-AES128-GCM-SHA256:DHE-RSA-AES256-GCM-SHA384:DHE-RSA-CHACHA20-POLY1305";
constexpr const char* kTls13Suites =
    "TLS_AES_128_GCM_SHA256:TLS_AES_256_GCM_SHA384:TLS_CHACHA20_POLY1305_SHA256";
constexpr const char* kGroups = "X25519:prime256v1:secp384r1";
}  // namespace

boost::asio::ssl::context make_server_tls_context(const std::filesystem::path& cert_file,
                                                  const std::filesystem::path& key_file) {
  namespace ssl = boost::asio::ssl;
  ssl::context ctx(ssl::context::tls_server);
  SSL_CTX* native = ctx.native_handle();
  SSL_CTX_set_min_proto_version(native, TLS1_2_VERSION);
  SSL_CTX_set_max_proto_version(native, TLS1_3_VERSION);
  ctx.set_options(ssl::context::default_workarounds | ssl::context::no_sslv2 | ssl::context::no_sslv3 |
                  ssl::context::no_tlsv1 | ssl::context::no_tlsv1_1 | ssl::context::single_dh_use);
  SSL_CTX_set_options(native, SSL_OP_NO_COMPRESSION | SSL_OP_NO_RENEGOTIATION);
  if (SSL_CTX_set_cipher_list(native, kTls12Ciphers) != 1 ||
      SSL_CTX_set_ciphersuites(native, kTls13Suites) != 1 || SSL_CTX_set1_groups_list(native, kGroups) != 1)
    throw Error(ErrorKind::internal, "tls_failed",
                "OpenSSL refused the Mozilla intermediate cipher settings");
  SSL_CTX_set_dh_auto(native, 1);  // ffdhe groups for the DHE suites
  try {
    ctx.use_certificate_chain_file(cert_file.string());
    ctx.use_private_key_file(key_file.string(), ssl::context::pem);
  } catch (const std::exception& e) {
    throw Error(
        ErrorKind::invalid, "bad_certificate",
        "cannot load certificate " + cert_file.string() + " / key " + key_file.string() + ": " + e.what());
  }
  return ctx;
}

}  // namespace telerobot::server
