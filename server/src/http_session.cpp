#include "http_session.hpp"

#include <spdlog/spdlog.h>
#include <boost/beast/websocket.hpp>

#include "api.hpp"
#include "http_request.hpp"
#include "json_body.hpp"
#include "limited_file.hpp"
#include "metrics.hpp"
#include "net_fail.hpp"
#include "websocket_session.hpp"

namespace telerobot::server {

namespace beast = boost::beast;
namespace http = beast::http;
namespace net = boost::asio;

namespace {
std::chrono::steady_clock::duration secs(double s) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(s));
}

template <class Body>
void common_headers(http::response<Body>& res, const ApiResponse& r) {
  res.set(http::field::server, "telerobotd");
  res.set(http::field::content_type, r.content_type);
  res.set(http::field::strict_transport_security, "max-age=31536000");
  res.set("X-Content-Type-Options", "nosniff");
  res.set("X-Frame-Options", "DENY");
  res.set("Referrer-Policy", "no-referrer");
  res.set("Cross-Origin-Opener-Policy", "same-origin");
  for (const auto& [k, v] : r.headers) res.insert(k, v);
}

}  // namespace

HttpSession::HttpSession(net::ip::tcp::socket&& socket, ServerContext& ctx,
                         std::shared_ptr<ConnectionSlot> slot)
    : stream_(std::move(socket), ctx.tls), ctx_(ctx), slot_(std::move(slot)) {
  ++ctx_.metrics.connections_open;
}

HttpSession::~HttpSession() {
  --ctx_.metrics.connections_open;
}

void HttpSession::run() {
  slot_->set_evict([weak = weak_from_this()] {
    if (auto self = weak.lock()) net::post(self->stream_.get_executor(), [self] { self->evict(); });
  });
  net::dispatch(stream_.get_executor(), [self = shared_from_this()] {
    beast::get_lowest_layer(self->stream_).expires_after(secs(self->ctx_.config.limits.handshake_timeout_s));
    self->stream_.async_handshake(net::ssl::stream_base::server,
                                  [self](beast::error_code ec) { self->on_handshake(ec); });
  });
}

// Evicted to make room for a newer connection: drop it without a word (it has not
// authenticated, and may be half-open).
void HttpSession::evict() {
  ++ctx_.metrics.connections_evicted;
  beast::get_lowest_layer(stream_).close();
}

void HttpSession::on_handshake(beast::error_code ec) {
  if (ec) return fail(ec, "tls handshake");
  do_read();
}

void HttpSession::do_read() {
  parser_.emplace();
  parser_->body_limit(ctx_.config.limits.max_body_bytes);
  parser_->header_limit(static_cast<std::uint32_t>(ctx_.config.limits.max_header_bytes));
  // One deadline for the whole request: a client that trickles bytes cannot hold it open;
  // a connection that has not yet shown a valid token gets the short one.
  const auto& lim = ctx_.config.limits;
  beast::get_lowest_layer(stream_).expires_after(secs(
      slot_->authenticated() ? lim.idle_timeout_s : std::min(lim.idle_timeout_s, lim.handshake_timeout_s)));
  http::async_read(
      stream_, buffer_, *parser_,
      [self = shared_from_this()](beast::error_code ec, std::size_t n) { self->on_read(ec, n); });
}

void HttpSession::on_read(beast::error_code ec, std::size_t) {
  if (ec == http::error::end_of_stream) return do_close();
  if (ec == http::error::body_limit)
    return send_error_and_close(
        413, "body_too_large",
        "the request body is larger than " + std::to_string(ctx_.config.limits.max_body_bytes) + " bytes");
  if (ec == http::error::header_limit)
    return send_error_and_close(431, "header_too_large", "the request headers are too large");
  if (ec == beast::error::timeout) return fail(ec, "read");
  if (ec && ec.category() == beast::error_code(http::error::bad_target).category())
    return send_error_and_close(400, "bad_request", "the request is not valid HTTP/1.1");
  if (ec) return fail(ec, "read");
  try {
    dispatch_request();
  } catch (const std::exception& e) {
    // The last catch for this connection: answer it, close it, and nothing else changes.
    spdlog::error("request from {}: {}", slot_->address(), printable(e.what(), 200));
    send_error_and_close(500, "internal", "the server failed to answer this request");
  }
}

void HttpSession::dispatch_request() {
  if (beast::websocket::is_upgrade(parser_->get())) return upgrade();
  handle_request();
}

void HttpSession::handle_request() {
  const auto& req = parser_->get();
  if (ctx_.shutting_down) {
    ApiResponse r;
    r.status = 503;
    r.body = error_json("shutting_down", "the server is shutting down");
    return send(std::move(r), false);
  }
  const bool keep_alive = req.keep_alive();
  // The reply may come from another thread (the planner, the controller): back to our strand.
  ctx_.api.handle(
      to_api_request(req, slot_->address()),
      [self = shared_from_this(), keep_alive](ApiResponse r) {
        auto shared = std::make_shared<ApiResponse>(std::move(r));
        net::post(self->stream_.get_executor(),
                  [self, shared, keep_alive] { self->send(std::move(*shared), keep_alive); });
      },
      [slot = slot_] { slot->mark_authenticated(); });
}

void HttpSession::upgrade() {
  const auto& req = parser_->get();
  std::string_view target = req.target();
  if (auto q = target.find('?'); q != std::string_view::npos) target = target.substr(0, q);
  if (target != "/api/v1/stream")
    return send_error_and_close(404, "not_found", "WebSocket upgrades are served at /api/v1/stream only");
  if (!valid_upgrade(req))
    return send_error_and_close(400, "bad_upgrade",
                                "a WebSocket upgrade needs GET, HTTP/1.1, Sec-WebSocket-Version: 13 and a "
                                "Sec-WebSocket-Key");
  auto verdict = ctx_.api.authorize_stream(to_api_request(req, slot_->address()));
  if (auto* err = std::get_if<ApiResponse>(&verdict)) return send(std::move(*err), false);
  slot_->mark_authenticated();
  beast::get_lowest_layer(stream_).expires_never();
  // The connection's slot moves with it.
  auto ws = std::make_shared<WebsocketSession>(std::move(stream_), ctx_, std::get<Principal>(verdict), slot_);
  ws->run(parser_->release());
}

template <class Message>
void HttpSession::write(std::shared_ptr<Message> res, bool close) {
  response_ = res;
  // A deadline of its own: the read's may have run out while a slow answer (a plan) was
  // computed, and a client that stops reading must not hold the connection forever.
  beast::get_lowest_layer(stream_).expires_after(secs(ctx_.config.limits.idle_timeout_s));
  http::async_write(stream_, *res, [self = shared_from_this(), close](beast::error_code e, std::size_t n) {
    self->on_write(close, e, n);
  });
}

void HttpSession::send(ApiResponse&& r, bool keep_alive) {
  const unsigned version = parser_ ? parser_->get().version() : 11;
  const bool close = !keep_alive;
  if (!r.file.empty()) {
    using FileBody = http::basic_file_body<LimitedFile>;
    FileBody::value_type body;
    beast::error_code ec;
    LimitedFile file;
    file.open(r.file.c_str(), beast::file_mode::scan, ec);
    if (!ec && r.file_bytes) file.set_limit(*r.file_bytes);
    if (!ec) body.reset(std::move(file), ec);
    if (!ec) {
      auto res = std::make_shared<http::response<FileBody>>(
          std::piecewise_construct, std::make_tuple(std::move(body)),
          std::make_tuple(static_cast<http::status>(r.status), version));
      common_headers(*res, r);
      res->keep_alive(keep_alive);
      res->prepare_payload();
      return write(std::move(res), close);
    }
    r.status = 404;
    r.file.clear();
    r.content_type = "application/json";
    r.body = error_json("not_found", "the file cannot be read");
  }
  auto res =
      std::make_shared<http::response<http::string_body>>(static_cast<http::status>(r.status), version);
  common_headers(*res, r);
  res->body() = std::move(r.body);
  res->keep_alive(keep_alive);
  res->prepare_payload();
  write(std::move(res), close);
}

void HttpSession::send_error_and_close(int status, const std::string& code, const std::string& message) {
  ApiResponse r;
  r.status = status;
  r.body = error_json(code, message);
  ctx_.metrics.count_request(status);
  drain_ = true;
  send(std::move(r), false);
}

void HttpSession::on_write(bool close, beast::error_code ec, std::size_t) {
  response_.reset();
  if (ec) return fail(ec, "write");
  if (close && drain_) return do_drain();
  if (close) return do_close();
  do_read();
}

// A refused request may still be arriving (a body over the limit): reading it away for a
// moment lets the client read our answer instead of a connection reset.
void HttpSession::do_drain() {
  if (drained_ == 0) beast::get_lowest_layer(stream_).expires_after(std::chrono::seconds(2));
  stream_.async_read_some(net::buffer(scratch_),
                          [self = shared_from_this()](beast::error_code ec, std::size_t n) {
                            self->drained_ += n;
                            if (ec || self->drained_ > 1024 * 1024) return self->do_close();
                            self->do_drain();
                          });
}

void HttpSession::do_close() {
  beast::get_lowest_layer(stream_).expires_after(std::chrono::seconds(5));
  stream_.async_shutdown([self = shared_from_this()](beast::error_code ec) {
    if (ec) fail(ec, "tls shutdown");
  });
}

}  // namespace telerobot::server
