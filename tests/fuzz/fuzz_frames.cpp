// WebSocket frames after an accepted upgrade: Beast's frame parser (masking, lengths,
// fragments, control frames) with the session's own limits, then each whole text message
// through the stream handler; a binary message ends the stream as the session ends it.
#include <boost/asio/io_context.hpp>
#include <boost/beast/_experimental/test/stream.hpp>
#include <boost/beast/core/buffers_to_string.hpp>
#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/websocket.hpp>
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_server.hpp"

namespace beast = boost::beast;
namespace websocket = beast::websocket;
using namespace telerobot;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto& srv = fuzz::FuzzServer::instance();
  const server::LimitsConfig limits;
  boost::asio::io_context ioc;
  beast::test::stream wire(ioc), client(ioc);
  wire.connect(client);  // what the server writes (the handshake answer, pongs) goes there
  wire.append(
      "GET /api/v1/stream HTTP/1.1\r\nHost: localhost\r\nUpgrade: websocket\r\nConnection: upgrade\r\n"
      "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n");
  wire.append(std::string_view(reinterpret_cast<const char*>(data), size));
  wire.close_remote();
  websocket::stream<beast::test::stream> ws(std::move(wire));
  ws.read_message_max(0);  // as the session: its own limit below
  beast::error_code ec;
  ws.accept(ec);
  fuzz::expect(!ec, "the canned upgrade was refused", ec.message());
  const server::Principal who{"operator", server::Role::operator_, false, {}};
  beast::flat_buffer buffer;
  for (int messages = 0; messages < 64;) {
    const std::size_t room = limits.max_ws_message_bytes + 1 - buffer.size();
    ws.read_some(buffer, room, ec);
    if (ec) break;
    if (buffer.size() > limits.max_ws_message_bytes) break;  // message_too_large, close 1009
    if (!ws.is_message_done()) continue;
    ++messages;
    if (ws.got_binary()) break;  // binary_not_supported, close 1003
    const std::string text = beast::buffers_to_string(buffer.data());
    buffer.consume(buffer.size());
    const std::string reply = srv.api().handle_stream_message(who, 9, nullptr, text);
    fuzz::expect(reply.empty() || nlohmann::json::parse(reply, nullptr, false).is_object(),
                 "a reply that is not JSON", reply);
  }
  srv.settle();
  return 0;
}
