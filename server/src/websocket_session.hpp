#pragma once
// One stream client: reads its messages, and writes telemetry and events through a
// per-session queue with a send-buffer limit. When the client reads too slowly, queued
// telemetry is dropped (oldest first) and the client is told with {"type":"dropped"}.
// Telemetry is written straight into the connection's TLS records (CipherSink), everything
// else through Beast; the sink sends both in the order OpenSSL made the records.
#include <array>
#include <boost/asio/io_context.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "auth.hpp"
#include "cipher_sink.hpp"
#include "connection_registry.hpp"
#include "server_context.hpp"
#include "stream_hub.hpp"

namespace telerobot::server {

class WebsocketSession : public StreamClient, public std::enable_shared_from_this<WebsocketSession> {
 public:
  using Stream = boost::beast::websocket::stream<boost::beast::ssl_stream<boost::beast::tcp_stream>>;
  WebsocketSession(boost::beast::ssl_stream<boost::beast::tcp_stream>&& stream, ServerContext& ctx,
                   Principal who, std::shared_ptr<ConnectionSlot> slot);
  ~WebsocketSession() override;
  void run(boost::beast::http::request<boost::beast::http::string_body> request);

  void send_telemetry(std::shared_ptr<const std::string> samples) override;
  void send_message(std::shared_ptr<const std::string> message) override;
  void close() override;

 private:
  struct Outgoing {
    bool telemetry;
    std::shared_ptr<const std::string> text;
    // The last message: close with this code once it is written (0: not the last).
    boost::beast::websocket::close_code close_after = boost::beast::websocket::close_code::none;
  };
  void on_accept(boost::beast::error_code ec);
  void do_read();
  void on_read(boost::beast::error_code ec, std::size_t bytes);
  void read_message();
  // Answers one JSON error, then closes with `code` (1009 too big, 1003 binary).
  void refuse_and_close(const std::string& error_code, const std::string& message,
                        boost::beast::websocket::close_code code);
  void do_close_after_refusal(boost::beast::websocket::close_code code);
  void enqueue(Outgoing item);
  void do_write();
  // Writes one text message as a single frame through the sink, now: a prefix, a body and a
  // suffix. False when the connection is lost.
  bool write_direct(std::string_view prefix, std::string_view body, std::string_view suffix);
  void on_sink_sent(bool failed);
  void on_write(boost::beast::error_code ec, std::size_t bytes);
  void finish();

  Stream ws_;
  // The connection's strand as its concrete type (the listener accepts on one): the hub's post
  // of every telemetry message skips any_io_executor's copies and property lookups.
  using Strand = boost::asio::strand<boost::asio::io_context::executor_type>;
  std::optional<Strand> strand_;  // empty if ws_'s executor is not such a strand
  SSL* ssl_;
  CipherSink sink_;  // after ws_: it writes to ws_'s socket, and is gone before ws_'s SSL
  ServerContext& ctx_;
  Principal who_;
  std::shared_ptr<ConnectionSlot> slot_;
  uint64_t id_;
  bool joined_ = false;
  bool finished_ = false;
  boost::beast::flat_buffer buffer_;

  // Touched only on the session's strand.
  std::deque<Outgoing> queue_;
  std::size_t queued_bytes_ = 0;
  bool writing_ = false;
  bool beast_writing_ = false;  // a message of ours is being written by Beast (on_write pending)
  bool closing_ = false;        // refused a message: nothing more is queued or read
  boost::beast::websocket::close_code close_after_current_ = boost::beast::websocket::close_code::none;
  // The message being written, as buffers: a telemetry message is written as its own
  // `{"type":"telemetry","seq":N,"samples":` prefix, the hub's shared samples text and `}`,
  // so the samples (a few KB) are never copied per client.
  std::array<char, 64> prefix_{};
  std::size_t prefix_size_ = 0;
  std::shared_ptr<const std::string> current_;
  std::string notice_;    // the `dropped` message being written
  std::string frame_;     // a message written through the sink: frame header and text
  uint64_t seq_ = 0;      // telemetry messages written so far
  uint64_t dropped_ = 0;  // dropped since the client was last told
};

}  // namespace telerobot::server
