#pragma once
// The server's TLS context: TLS 1.2 and 1.3 only, Mozilla "intermediate" ciphers and groups.
#include <boost/asio/ssl/context.hpp>
#include <filesystem>

namespace telerobot::server {

// Throws telerobot::Error(invalid) when the certificate or key cannot be loaded.
boost::asio::ssl::context make_server_tls_context(const std::filesystem::path& cert_file,
                                                  const std::filesystem::path& key_file);

}  // namespace telerobot::server
