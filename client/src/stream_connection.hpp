#pragma once
// The client side of `WS /api/v1/stream`: connects synchronously, then reads and writes
// asynchronously on one io_context thread with a write queue and a heartbeat timer.
#include <boost/asio/io_context.hpp>
#include <boost/asio/ssl/context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <deque>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "https_client.hpp"

namespace telerobot::ctl {

class StreamConnection {
 public:
  using Handler = std::function<void(const nlohmann::json&)>;
  // Throws CtlError when the upgrade is refused (with the server's message).
  StreamConnection(boost::asio::io_context& ioc, boost::asio::ssl::context& tls, const ServerUrl& url,
                   const std::string& token);
  // Starts reading; `on_message` gets every server message, `on_closed` the reason once.
  void start(Handler on_message, std::function<void(const std::string&)> on_closed);
  void send(const nlohmann::json& message);
  // Sends {"type":"heartbeat"} every `period` until close().
  void start_heartbeat(std::chrono::milliseconds period);
  void close();

 private:
  void do_read();
  void do_write();
  void tick();

  boost::asio::io_context& ioc_;
  boost::beast::websocket::stream<boost::beast::ssl_stream<boost::beast::tcp_stream>> ws_;
  boost::beast::flat_buffer buffer_;
  std::deque<std::string> queue_;
  bool writing_ = false;
  bool closed_ = false;
  boost::asio::steady_timer heartbeat_;
  std::chrono::milliseconds period_{100};
  Handler on_message_;
  std::function<void(const std::string&)> on_closed_;
};

}  // namespace telerobot::ctl
