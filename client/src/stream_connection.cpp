#include "stream_connection.hpp"

#include <openssl/ssl.h>

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl/host_name_verification.hpp>
#include <boost/beast/http.hpp>

namespace telerobot::ctl {

namespace beast = boost::beast;
namespace websocket = beast::websocket;
namespace net = boost::asio;

StreamConnection::StreamConnection(net::io_context& ioc, net::ssl::context& tls, const ServerUrl& url,
                                   const std::string& token)
    : ioc_(ioc), ws_(ioc, tls), heartbeat_(ioc) {
  set_sni(ws_.next_layer().native_handle(), url.host);
  ws_.next_layer().set_verify_callback(net::ssl::host_name_verification(url.host));
  net::ip::tcp::resolver resolver(ioc);
  beast::error_code ec;
  auto results = resolver.resolve(url.host, url.port, ec);
  if (ec) throw CtlError("cannot resolve " + url.host + ": " + ec.message());
  auto& tcp = beast::get_lowest_layer(ws_);
  tcp.expires_after(std::chrono::seconds(10));
  tcp.connect(results, ec);
  if (ec) throw CtlError("cannot connect to " + url.host + ":" + url.port + ": " + ec.message());
  ws_.next_layer().handshake(net::ssl::stream_base::client, ec);
  if (ec) throw CtlError("TLS handshake failed: " + ec.message());
  tcp.expires_never();
  ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::client));
  ws_.set_option(websocket::stream_base::decorator([token](websocket::request_type& req) {
    req.set(beast::http::field::user_agent, "telerobotctl");
    if (!token.empty()) req.set(beast::http::field::authorization, "Bearer " + token);
  }));
  websocket::response_type res;
  ws_.handshake(res, url.host + ":" + url.port, "/api/v1/stream", ec);
  if (ec) {
    if (res.result_int() >= 400) throw_server_error(static_cast<int>(res.result_int()), res.body());
    throw CtlError("the stream upgrade failed: " + ec.message());
  }
  ws_.read_message_max(64 * 1024 * 1024);
  ws_.text(true);
}

void StreamConnection::start(Handler on_message, std::function<void(const std::string&)> on_closed) {
  on_message_ = std::move(on_message);
  on_closed_ = std::move(on_closed);
  do_read();
}

void StreamConnection::do_read() {
  ws_.async_read(buffer_, [this](beast::error_code ec, std::size_t) {
    if (ec) {
      const bool was_closed = closed_;
      closed_ = true;
      heartbeat_.cancel();
      if (on_closed_ && !was_closed)
        on_closed_(ec == websocket::error::closed ? "the server closed the stream" : ec.message());
      return;
    }
    nlohmann::json msg;
    try {
      msg = nlohmann::json::parse(beast::buffers_to_string(buffer_.data()));
    } catch (const std::exception&) {
      msg = nullptr;
    }
    buffer_.consume(buffer_.size());
    if (on_message_ && !msg.is_null()) on_message_(msg);
    if (!closed_) do_read();
  });
}

void StreamConnection::send(const nlohmann::json& message) {
  if (closed_) return;
  queue_.push_back(message.dump());
  if (!writing_) do_write();
}

void StreamConnection::do_write() {
  if (queue_.empty() || closed_) {
    writing_ = false;
    return;
  }
  writing_ = true;
  ws_.async_write(net::buffer(queue_.front()), [this](beast::error_code ec, std::size_t) {
    queue_.pop_front();
    if (ec) {
      writing_ = false;
      return;
    }
    do_write();
  });
}

void StreamConnection::start_heartbeat(std::chrono::milliseconds period) {
  period_ = period;
  tick();
}

void StreamConnection::tick() {
  heartbeat_.expires_after(period_);
  heartbeat_.async_wait([this](beast::error_code ec) {
    if (ec || closed_) return;
    send({{"type", "heartbeat"}});
    tick();
  });
}

void StreamConnection::close() {
  if (closed_) return;
  closed_ = true;
  heartbeat_.cancel();
  ws_.async_close(websocket::close_code::normal, [](beast::error_code) {});
}

}  // namespace telerobot::ctl
