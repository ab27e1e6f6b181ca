#pragma once
// One TLS connection speaking HTTP/1.1: reads a request, answers it through Api, and hands
// `WS /api/v1/stream` upgrades to a websocket_session. Until a request on it carries valid
// credentials the connection is "unauthenticated": short deadlines, and the first to be
// evicted when the connection caps are reached (connection_registry.hpp).
#include <array>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <memory>
#include <optional>
#include <string>

#include "connection_registry.hpp"
#include "server_context.hpp"

namespace telerobot::server {

struct ApiResponse;

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  using Stream = boost::beast::ssl_stream<boost::beast::tcp_stream>;
  HttpSession(boost::asio::ip::tcp::socket&& socket, ServerContext& ctx,
              std::shared_ptr<ConnectionSlot> slot);
  ~HttpSession();
  void run();

 private:
  void on_handshake(boost::beast::error_code ec);
  void do_read();
  void on_read(boost::beast::error_code ec, std::size_t bytes);
  void dispatch_request();
  void handle_request();
  void upgrade();
  void send(ApiResponse&& response, bool keep_alive);
  // A file's body (ApiResponse::file): opened, then read chunk by chunk, on the disk's
  // threads; written here as each chunk comes. false: the disk's queue is full.
  bool read_file(bool first);
  void on_file_read(bool first);
  template <class Message>
  void write(std::shared_ptr<Message> message, bool close);
  void on_write(bool close, boost::beast::error_code ec, std::size_t bytes);
  void send_error_and_close(int status, const std::string& code, const std::string& message);
  void do_close();
  void do_drain();
  void evict();

  Stream stream_;
  ServerContext& ctx_;
  std::shared_ptr<ConnectionSlot> slot_;
  boost::beast::flat_buffer buffer_;
  std::optional<boost::beast::http::request_parser<boost::beast::http::string_body>> parser_;
  std::shared_ptr<void> response_;  // keeps the message alive during the write
  struct FileTransfer;
  std::shared_ptr<FileTransfer> file_;  // the file being sent
  bool head_ = false;                   // the request being answered is a HEAD: headers only
  bool drain_ = false;                  // read and discard what the peer still sends before closing
  std::size_t drained_ = 0;
  std::array<char, 16 * 1024> scratch_{};
};

}  // namespace telerobot::server
