#include "listener.hpp"

#include <spdlog/spdlog.h>
#include <sys/resource.h>

#include <boost/asio/strand.hpp>

#include "http_session.hpp"
#include "metrics.hpp"

namespace telerobot::server {

namespace net = boost::asio;

std::size_t raise_file_limit(std::size_t wanted) {
  rlimit rl{};
  if (getrlimit(RLIMIT_NOFILE, &rl) != 0) return 0;
  if (rl.rlim_cur < wanted && rl.rlim_cur < rl.rlim_max) {
    rl.rlim_cur = std::min<rlim_t>(rl.rlim_max, wanted);
    setrlimit(RLIMIT_NOFILE, &rl);
    getrlimit(RLIMIT_NOFILE, &rl);
  }
  return static_cast<std::size_t>(rl.rlim_cur);
}

Listener::Listener(net::io_context& ioc, net::ip::tcp::endpoint endpoint, ServerContext& ctx)
    : ioc_(ioc), acceptor_(net::make_strand(ioc)), backoff_(acceptor_.get_executor()), ctx_(ctx) {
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
    self->backoff_.cancel();
  });
}

void Listener::do_accept() {
  // Each connection gets its own strand: its handlers never run concurrently.
  acceptor_.async_accept(net::make_strand(ioc_),
                         [self = shared_from_this()](boost::system::error_code ec, net::ip::tcp::socket s) {
                           self->on_accept(ec, std::move(s));
                         });
}

void Listener::back_off() {
  // Out of descriptors: the pending connection stays in the backlog, so accepting again at
  // once would spin. The cap on connections comes down to what the descriptors allow (less
  // a few for files and new sockets), which frees unauthenticated ones now and makes each
  // later accept evict the oldest of them, so that a flood drains at accept speed and a
  // valid operator behind it gets in; then wait a moment for the descriptors to close.
  ++ctx_.metrics.accept_backoffs;
  const std::size_t open = ctx_.connections.open();
  const std::size_t fit = open > 8 ? open - 8 : 1;
  if (!warned_fds_) {
    spdlog::warn("accept: out of file descriptors with {} connections open; at most {} from now on", open,
                 fit);
    warned_fds_ = true;
  }
  ctx_.connections.shrink_total(fit);
  backoff_.expires_after(std::chrono::milliseconds(10));
  backoff_.async_wait([self = shared_from_this()](boost::system::error_code ec) {
    if (!ec && self->acceptor_.is_open()) self->do_accept();
  });
}

void Listener::on_accept(boost::system::error_code ec, net::ip::tcp::socket socket) {
  if (ec == net::error::operation_aborted || !acceptor_.is_open()) return;  // stopped
  if (ec == net::error::no_descriptors || ec.value() == ENFILE || ec == net::error::no_buffer_space ||
      ec == net::error::no_memory)
    return back_off();
  warned_fds_ = false;
  if (ec) {
    spdlog::debug("accept: {}", ec.message());
    return do_accept();
  }
  try {
    boost::system::error_code ep_ec;
    const auto remote = socket.remote_endpoint(ep_ec);
    if (!ep_ec) {
      ++ctx_.metrics.connections_total;
      auto slot = ctx_.connections.admit(remote.address().to_string());
      if (!slot) {
        // Every connection under the cap has authenticated: refuse this one before any TLS.
        ++ctx_.metrics.connections_refused;
        socket.close(ep_ec);
      } else {
        std::make_shared<HttpSession>(std::move(socket), ctx_, std::move(slot))->run();
      }
    }
  } catch (const std::exception& e) {
    spdlog::error("accept: {}", e.what());
  }
  do_accept();
}

}  // namespace telerobot::server
