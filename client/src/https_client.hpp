#pragma once
// A small synchronous HTTPS client for the public API (one connection per request).
#include <openssl/ssl.h>

#include <boost/asio/ssl/context.hpp>
#include <memory>
#include <optional>
#include <ostream>
#include <stdexcept>
#include <string>

namespace telerobot::ctl {

struct ServerUrl {
  std::string host;
  std::string port = "8443";
  static ServerUrl parse(const std::string& url);  // https://HOST[:PORT][/]
};

// A refusal by the server (its message) or a failure to reach it.
class CtlError : public std::runtime_error {
 public:
  CtlError(const std::string& message, int status = 0, std::string code = {})
      : std::runtime_error(message), status_(status), code_(std::move(code)) {}
  int status() const { return status_; }
  const std::string& code() const { return code_; }

 private:
  int status_;
  std::string code_;
};

struct HttpAnswer {
  int status = 0;
  std::string body;
};

class HttpsClient {
 public:
  // `ca_file` empty: the system's trust store.
  HttpsClient(ServerUrl url, std::string token, const std::string& ca_file);
  // Throws CtlError with the server's error message for any status >= 400.
  HttpAnswer request(const std::string& method, const std::string& target,
                     const std::optional<std::string>& body = {});
  // GET streamed to `out`. Throws CtlError on >= 400.
  void download(const std::string& target, std::ostream& out);

  const ServerUrl& url() const { return url_; }
  const std::string& token() const { return token_; }
  boost::asio::ssl::context& tls() { return *tls_; }

 private:
  ServerUrl url_;
  std::string token_;
  std::unique_ptr<boost::asio::ssl::context> tls_;
};

// Makes the client's TLS context: TLS 1.2+, peer verification against `ca_file`.
std::unique_ptr<boost::asio::ssl::context> make_client_tls(const std::string& ca_file);
// SNI for host names (not for IP addresses, RFC 6066).
void set_sni(SSL* ssl, const std::string& host);
[[noreturn]] void throw_server_error(int status, const std::string& body);

}  // namespace telerobot::ctl
