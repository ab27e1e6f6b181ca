#pragma once
// A local certificate authority for out-of-the-box HTTPS: on first start it makes a CA and
// a server certificate for localhost (and the bind address) in `dir`, later starts reuse them.
#include <filesystem>
#include <string>

namespace telerobot::server {

struct LocalCertificate {
  std::filesystem::path ca_cert;
  std::filesystem::path cert;  // server certificate, signed by the CA
  std::filesystem::path key;   // server private key (mode 0600)
  bool generated = false;      // made on this start
};

// Throws telerobot::Error(internal) when OpenSSL or the file system fails.
LocalCertificate ensure_local_certificate(const std::filesystem::path& dir, const std::string& bind_address);

}  // namespace telerobot::server
