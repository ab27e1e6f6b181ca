#pragma once
// Accepts TCP connections, admits them (connection_registry.hpp) before any TLS work, and
// hands each admitted one to an http_session. Out of file descriptors, it frees one and
// backs off instead of spinning.
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <memory>

#include "server_context.hpp"

namespace telerobot::server {

class Listener : public std::enable_shared_from_this<Listener> {
 public:
  // Throws boost::system::system_error when the address cannot be bound.
  Listener(boost::asio::io_context& ioc, boost::asio::ip::tcp::endpoint endpoint, ServerContext& ctx);
  void run();
  void stop();
  boost::asio::ip::tcp::endpoint local_endpoint() const { return acceptor_.local_endpoint(); }

 private:
  void do_accept();
  void on_accept(boost::system::error_code ec, boost::asio::ip::tcp::socket socket);
  void back_off();

  boost::asio::io_context& ioc_;
  boost::asio::ip::tcp::acceptor acceptor_;
  boost::asio::steady_timer backoff_;
  ServerContext& ctx_;
  bool warned_fds_ = false;
};

// Raises the soft limit on open files towards the hard limit so that `wanted` descriptors
// fit; returns the limit in effect.
std::size_t raise_file_limit(std::size_t wanted);

}  // namespace telerobot::server
