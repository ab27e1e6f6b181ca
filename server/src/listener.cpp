#include "listener.hpp"

#include <spdlog/spdlog.h>
#include <boost/asio/strand.hpp>

#include "http_session.hpp"
#include "metrics.hpp"

namespace telerobot::server {

namespace net = boost::asio;

Listener::Listener(net::io_context& ioc, net::ip::tcp::endpoint endpoint, ServerContext& ctx)
    : ioc_(ioc), acceptor_(net::make_strand(ioc)), ctx_(ctx) {
  acceptor_.open(endpoint.protocol());
  acceptor_.set_option(net::socket_base::reuse_address(true));
  acceptor_.bind(endpoint);
  acceptor_.listen(net::socket_base::max_listen_connections);
}

void Listener::run() {
  do_accept();
}

void Listener::stop() {
  net::post(acceptor_.get_executor(), [self = shared_from_this()] {
    boost::system::error_code ec;
    self->acceptor_.close(ec);
  });
}

void Listener::do_accept() {
  // Each connection gets its own strand: its handlers never run concurrently.
  acceptor_.async_accept(net::make_strand(ioc_),
                         [self = shared_from_this()](boost::system::error_code ec, net::ip::tcp::socket s) {
                           self->on_accept(ec, std::move(s));
                         });
}

void Listener::on_accept(boost::system::error_code ec, net::ip::tcp::socket socket) {
  if (ec == net::error::operation_aborted || !acceptor_.is_open()) return;  // stopped
  if (ec) {
    spdlog::warn("accept: {}", ec.message());
  } else {
    boost::system::error_code ep_ec;
    const auto remote = socket.remote_endpoint(ep_ec);
    if (!ep_ec) {
      std::string address = remote.address().to_string();
      ++ctx_.metrics.connections_total;
      const bool admitted = ctx_.connections.acquire(address);
      if (!admitted) ++ctx_.metrics.connections_refused;
      std::make_shared<HttpSession>(std::move(socket), ctx_, std::move(address), admitted)->run();
    }
  }
  do_accept();
}

}  // namespace telerobot::server
