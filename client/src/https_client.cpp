#include "https_client.hpp"

#include <openssl/ssl.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl/host_name_verification.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <nlohmann/json.hpp>

namespace telerobot::ctl {

namespace beast = boost::beast;
namespace http = beast::http;
namespace net = boost::asio;
namespace ssl = net::ssl;

ServerUrl ServerUrl::parse(const std::string& url) {
  const std::string scheme = "https://";
  if (url.compare(0, scheme.size(), scheme) != 0)
    throw CtlError("the server URL must start with https://: " + url);
  std::string rest = url.substr(scheme.size());
  if (auto slash = rest.find('/'); slash != std::string::npos) rest.resize(slash);
  ServerUrl u;
  if (!rest.empty() && rest.front() == '[') {
    const auto close = rest.find(']');
    if (close == std::string::npos) throw CtlError("bad IPv6 address in " + url);
    u.host = rest.substr(1, close - 1);
    if (close + 1 < rest.size() && rest[close + 1] == ':') u.port = rest.substr(close + 2);
  } else if (auto colon = rest.rfind(':'); colon != std::string::npos) {
    u.host = rest.substr(0, colon);
    u.port = rest.substr(colon + 1);
  } else {
    u.host = rest;
    u.port = "443";
  }
  if (u.host.empty()) throw CtlError("no host in " + url);
  return u;
}

std::unique_ptr<ssl::context> make_client_tls(const std::string& ca_file) {
  auto ctx = std::make_unique<ssl::context>(ssl::context::tls_client);
  SSL_CTX_set_min_proto_version(ctx->native_handle(), TLS1_2_VERSION);
  ctx->set_verify_mode(ssl::verify_peer);
  try {
    if (ca_file.empty())
      ctx->set_default_verify_paths();
    else
      ctx->load_verify_file(ca_file);
  } catch (const std::exception& e) {
    throw CtlError("cannot load the CA file '" + ca_file + "': " + e.what());
  }
  return ctx;
}

void set_sni(SSL* ssl, const std::string& host) {
  boost::system::error_code ec;
  net::ip::make_address(host, ec);
  if (!ec) return;
  SSL_ctrl(ssl, SSL_CTRL_SET_TLSEXT_HOSTNAME, TLSEXT_NAMETYPE_host_name, const_cast<char*>(host.c_str()));
}

void throw_server_error(int status, const std::string& body) {
  std::string message = "the server answered " + std::to_string(status);
  std::string code;
  try {
    auto j = nlohmann::json::parse(body);
    message = j.at("error").at("message").get<std::string>();
    code = j.at("error").at("code").get<std::string>();
  } catch (const std::exception&) {
  }
  throw CtlError(message + (code.empty() ? "" : " (" + code + ", " + std::to_string(status) + ")"), status,
                 code);
}

HttpsClient::HttpsClient(ServerUrl url, std::string token, const std::string& ca_file)
    : url_(std::move(url)), token_(std::move(token)), tls_(make_client_tls(ca_file)) {}

namespace {

struct Connection {
  net::io_context ioc;
  beast::ssl_stream<beast::tcp_stream> stream;
  Connection(ssl::context& tls, const ServerUrl& url) : stream(ioc, tls) {
    set_sni(stream.native_handle(), url.host);
    stream.set_verify_callback(ssl::host_name_verification(url.host));
    net::ip::tcp::resolver resolver(ioc);
    beast::error_code ec;
    auto results = resolver.resolve(url.host, url.port, ec);
    if (ec) throw CtlError("cannot resolve " + url.host + ": " + ec.message());
    beast::get_lowest_layer(stream).expires_after(std::chrono::seconds(10));
    beast::get_lowest_layer(stream).connect(results, ec);
    if (ec) throw CtlError("cannot connect to " + url.host + ":" + url.port + ": " + ec.message());
    stream.handshake(ssl::stream_base::client, ec);
    if (ec) throw CtlError("TLS handshake with " + url.host + " failed: " + ec.message());
  }
};

http::request<http::string_body> make_request(const std::string& method, const std::string& target,
                                              const ServerUrl& url, const std::string& token) {
  http::request<http::string_body> req(http::string_to_verb(method), target, 11);
  req.set(http::field::host, url.host + ":" + url.port);
  req.set(http::field::user_agent, "telerobotctl");
  if (!token.empty()) req.set(http::field::authorization, "Bearer " + token);
  return req;
}

}  // namespace

HttpAnswer HttpsClient::request(const std::string& method, const std::string& target,
                                const std::optional<std::string>& body) {
  Connection c(*tls_, url_);
  auto req = make_request(method, target, url_, token_);
  if (body) {
    req.set(http::field::content_type, "application/json");
    req.body() = *body;
  }
  req.prepare_payload();
  beast::error_code ec;
  beast::get_lowest_layer(c.stream).expires_after(std::chrono::seconds(60));
  http::write(c.stream, req, ec);
  if (ec) throw CtlError("sending the request failed: " + ec.message());
  beast::flat_buffer buffer;
  http::response_parser<http::string_body> parser;
  parser.body_limit(256 * 1024 * 1024);
  http::read(c.stream, buffer, parser, ec);
  if (ec) throw CtlError("reading the answer failed: " + ec.message());
  HttpAnswer a{static_cast<int>(parser.get().result_int()), parser.get().body()};
  c.stream.shutdown(ec);  // the server may simply close; nothing to report
  if (a.status >= 400) throw_server_error(a.status, a.body);
  return a;
}

void HttpsClient::download(const std::string& target, std::ostream& out) {
  Connection c(*tls_, url_);
  auto req = make_request("GET", target, url_, token_);
  beast::error_code ec;
  beast::get_lowest_layer(c.stream).expires_never();
  http::write(c.stream, req, ec);
  if (ec) throw CtlError("sending the request failed: " + ec.message());
  beast::flat_buffer buffer;
  http::response_parser<http::buffer_body> parser;
  parser.body_limit(boost::none);
  http::read_header(c.stream, buffer, parser, ec);
  if (ec) throw CtlError("reading the answer failed: " + ec.message());
  const int status = static_cast<int>(parser.get().result_int());
  std::string error_body;
  char chunk[64 * 1024];
  while (!parser.is_done()) {
    parser.get().body().data = chunk;
    parser.get().body().size = sizeof chunk;
    http::read(c.stream, buffer, parser, ec);
    if (ec == http::error::need_buffer) ec = {};
    if (ec) throw CtlError("reading the answer failed: " + ec.message());
    const std::size_t n = sizeof chunk - parser.get().body().size;
    if (status >= 400)
      error_body.append(chunk, n);
    else
      out.write(chunk, static_cast<std::streamsize>(n));
  }
  if (status >= 400) throw_server_error(status, error_body);
}

}  // namespace telerobot::ctl
