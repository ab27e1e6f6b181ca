#include "http_session.hpp"

#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <boost/beast/websocket.hpp>
#include <cerrno>
#include <cstring>

#include "api.hpp"
#include "disk_pool.hpp"
#include "http_request.hpp"
#include "json_body.hpp"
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
  head_ = false;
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
  // HEAD is answered wherever GET is, with GET's status and headers and no body (RFC 9110 9.3.2).
  head_ = parser_->get().method() == http::verb::head;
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
  ApiRequest api_request = to_api_request(req, slot_->address());
  if (head_) api_request.method = "GET";  // routed as a GET; send() leaves the body out
  // The reply may come from another thread (the planner, the controller): back to our strand.
  ctx_.api.handle(
      std::move(api_request),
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

// A file being sent: opened and read in chunks on the disk's threads (disk_pool.hpp), written
// here. Shared with the job reading it, which may outlive the session on a hung disk.
struct HttpSession::FileTransfer {
  static constexpr std::size_t kChunk = 64 * 1024;
  ApiResponse meta;
  bool keep_alive = false;
  unsigned version = 11;
  int fd = -1;
  uint64_t size = 0;    // what is sent: the file's size when opened, or its whole rows
  uint64_t offset = 0;  // read so far
  std::vector<char> buf;
  std::size_t n = 0;  // bytes of buf to send next
  int error = 0;      // errno of the open or of a read; ENOENT for what is not a regular file
  bool cut = false;   // the file ended before `size`
  http::response<http::buffer_body> res;
  std::optional<http::response_serializer<http::buffer_body>> serializer;

  FileTransfer() = default;
  FileTransfer(const FileTransfer&) = delete;
  FileTransfer& operator=(const FileTransfer&) = delete;
  ~FileTransfer() {
    if (fd >= 0) ::close(fd);
  }

  // On a disk thread: may block as long as the disk does.
  void open() {
    // O_NONBLOCK: a FIFO put where a file should be must not hold the thread either.
    fd = ::open(meta.file.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY | O_NONBLOCK);
    if (fd < 0) {
      error = errno;
      return;
    }
    struct stat st {};
    if (::fstat(fd, &st) != 0) {
      error = errno;
      return;
    }
    if (!S_ISREG(st.st_mode)) {
      error = ENOENT;
      return;
    }
    ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK);  // a file system may honour it
    size = static_cast<uint64_t>(st.st_size);
    if (meta.file_whole_rows) size = whole_rows(size);
    if (error == 0) read_chunk();
  }

  // Up to the last newline within the file's last 64 KB (a record still being written, or cut).
  uint64_t whole_rows(uint64_t file_size) {
    const uint64_t from = file_size > kChunk ? file_size - kChunk : 0;
    std::vector<char> tail(static_cast<std::size_t>(file_size - from));
    const std::size_t got = read_at(tail.data(), tail.size(), from);
    if (error != 0) return 0;
    for (std::size_t i = got; i > 0; --i)
      if (tail[i - 1] == '\n') return from + i;
    return 0;
  }

  void read_chunk() {
    const auto want = static_cast<std::size_t>(std::min<uint64_t>(kChunk, size - offset));
    if (buf.size() < want) buf.resize(want);
    n = read_at(buf.data(), want, offset);
    offset += n;
    if (error == 0 && n < want) cut = true;
  }

  std::size_t read_at(char* to, std::size_t want, uint64_t at) {
    std::size_t got = 0;
    while (got < want) {
      const ssize_t r = ::pread(fd, to + got, want - got, static_cast<off_t>(at + got));
      if (r > 0) {
        got += static_cast<std::size_t>(r);
      } else if (r == 0) {
        break;
      } else if (errno != EINTR) {
        error = errno;
        break;
      }
    }
    return got;
  }
};

void HttpSession::send(ApiResponse&& r, bool keep_alive) {
  const unsigned version = parser_ ? parser_->get().version() : 11;
  const bool close = !keep_alive;
  if (!r.file.empty()) {
    auto t = std::make_shared<FileTransfer>();
    t->meta = std::move(r);
    t->keep_alive = keep_alive;
    t->version = version;
    file_ = t;
    if (read_file(true)) return;
    file_.reset();
    ctx_.metrics.count_request(503);
    ApiResponse busy;
    busy.status = 503;
    busy.body = error_json("busy", "the server's disk is busy (" + std::to_string(ctx_.disk.max_queued()) +
                                       " reads waiting); try again in a moment");
    busy.headers.emplace_back("Retry-After", "1");
    return send(std::move(busy), keep_alive);
  }
  auto res =
      std::make_shared<http::response<http::string_body>>(static_cast<http::status>(r.status), version);
  common_headers(*res, r);
  res->body() = std::move(r.body);
  res->keep_alive(keep_alive);
  res->prepare_payload();
  if (head_) res->body().clear();  // the length GET's body would have, and no body
  write(std::move(res), close);
}

bool HttpSession::read_file(bool first) {
  // The job holds the session (no read or write of ours is pending meanwhile); a job the disk
  // holds past the server's end is left behind whole (disk_pool.hpp).
  return ctx_.disk.submit(
      [self = shared_from_this(), t = file_, first](const DiskPool::Deliver& deliver) {
        if (first)
          t->open();
        else
          t->read_chunk();
        deliver(
            [&] { net::post(self->stream_.get_executor(), [self, first] { self->on_file_read(first); }); });
      },
      !first);
}

void HttpSession::on_file_read(bool first) {
  FileTransfer& t = *file_;
  const bool close = !t.keep_alive;
  if (first) {
    // Counted here, not when the route answered: only now is it known whether the file opened.
    ctx_.metrics.count_request(t.error != 0 ? 404 : t.meta.status);
    if (t.error != 0) {
      ApiResponse missing;
      missing.status = 404;
      missing.body = t.meta.file_missing_code.empty()
                         ? error_json("not_found", "the file cannot be read")
                         : error_json(t.meta.file_missing_code, t.meta.file_missing_message);
      const bool keep_alive = t.keep_alive;
      file_.reset();
      return send(std::move(missing), keep_alive);
    }
    if (head_) {
      auto res = std::make_shared<http::response<http::empty_body>>(static_cast<http::status>(t.meta.status),
                                                                    t.version);
      common_headers(*res, t.meta);
      res->content_length(t.size);
      res->keep_alive(t.keep_alive);
      file_.reset();
      return write(std::move(res), close);
    }
    t.res = http::response<http::buffer_body>(static_cast<http::status>(t.meta.status), t.version);
    common_headers(t.res, t.meta);
    t.res.content_length(t.size);
    t.res.keep_alive(t.keep_alive);
    t.serializer.emplace(t.res);
  } else if (t.error != 0 || t.cut) {
    // The file shrank or failed under us: the length sent cannot be met, so the connection ends.
    spdlog::warn("{}: {} while it was sent", t.meta.file.string(),
                 t.error != 0 ? std::strerror(t.error) : "the file ended early");
    file_.reset();
    return do_close();
  }
  auto& body = t.res.body();
  body.data = t.n > 0 ? t.buf.data() : nullptr;
  body.size = t.n;
  body.more = t.offset < t.size;
  beast::get_lowest_layer(stream_).expires_after(secs(ctx_.config.limits.idle_timeout_s));
  http::async_write(stream_, *t.serializer,
                    [self = shared_from_this(), close](beast::error_code ec, std::size_t) {
                      if (ec == http::error::need_buffer) ec = {};
                      if (ec) {
                        self->file_.reset();
                        return fail(ec, "write");
                      }
                      if (self->file_->serializer->is_done()) {
                        self->file_.reset();
                        return self->on_write(close, {}, 0);
                      }
                      if (!self->read_file(false)) {  // the server is ending
                        self->file_.reset();
                        self->do_close();
                      }
                    });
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
