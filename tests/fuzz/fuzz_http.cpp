// A whole HTTP request, as bytes off the wire, through Beast's parser (the server's limits),
// authentication and the router against a controller in lockstep.
#include <boost/asio/buffer.hpp>
#include <boost/beast/http/parser.hpp>
#include <boost/beast/websocket/rfc6455.hpp>
#include <cstddef>
#include <cstdint>

#include "fuzz_server.hpp"
#include "http_request.hpp"

namespace http = boost::beast::http;
using namespace telerobot;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto& srv = fuzz::FuzzServer::instance();
  const server::LimitsConfig limits;
  // Several requests on one connection, as keep-alive would bring them.
  std::size_t used = 0;
  for (int n = 0; n < 4 && used < size; ++n) {
    http::request_parser<http::string_body> parser;
    parser.eager(true);
    parser.body_limit(limits.max_body_bytes);
    parser.header_limit(static_cast<std::uint32_t>(limits.max_header_bytes));
    boost::beast::error_code ec;
    while (!ec && used < size && !parser.is_done()) {
      const std::size_t took = parser.put(boost::asio::buffer(data + used, size - used), ec);
      used += took;
      if (took == 0) break;
    }
    if (!ec && !parser.is_done()) parser.put_eof(ec);
    if (ec || !parser.is_done()) break;  // the session answers these from Beast's error alone
    const auto request = server::to_api_request(parser.get(), "127.0.0.1");
    if (boost::beast::websocket::is_upgrade(parser.get())) {
      if (server::valid_upgrade(parser.get())) srv.api().authorize_stream(request);
    } else {
      srv.call(request);
    }
  }
  srv.settle();
  return 0;
}
