#include "websocket_session.hpp"

#include <spdlog/spdlog.h>

#include <openssl/err.h>
#include <openssl/ssl.h>

#include <charconv>
#include <cstring>
#include <nlohmann/json.hpp>
#include <string_view>

#include "api.hpp"
#include "json_body.hpp"
#include "live_watchdog.hpp"
#include "metrics.hpp"
#include "net_fail.hpp"
#include "send_batch.hpp"

namespace telerobot::server {

namespace beast = boost::beast;
namespace websocket = beast::websocket;
namespace net = boost::asio;

namespace {
constexpr std::size_t kTelemetryOverheadBytes = 48;  // {"type":"telemetry","seq":N,"samples":...}
constexpr std::string_view kTelemetryPrefix = R"({"type":"telemetry","seq":)";
constexpr std::string_view kSamplesKey = R"(,"samples":)";
std::chrono::steady_clock::duration secs(double s) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(s));
}
}  // namespace

void fail(beast::error_code ec, const char* what) {
  // Benign: the peer went away without TLS close_notify, our own cancellations at shutdown,
  // orderly WebSocket closes, EOF and resets. Anything else is worth a debug line only: a
  // network error concerns one connection and never the server.
  if (ec == net::ssl::error::stream_truncated || ec == net::error::operation_aborted ||
      ec == websocket::error::closed || ec == net::error::eof || ec == net::error::connection_reset ||
      ec == beast::error::timeout)
    return;
  spdlog::debug("{}: {}", what, ec.message());
}

WebsocketSession::WebsocketSession(beast::ssl_stream<beast::tcp_stream>&& stream, ServerContext& ctx,
                                   Principal who, std::shared_ptr<ConnectionSlot> slot)
    : ws_(std::move(stream)),
      ssl_(ws_.next_layer().native_handle()),
      sink_(beast::get_lowest_layer(ws_).socket(), 8 * ctx.config.stream.send_buffer_limit_bytes,
            [this](bool failed) { on_sink_sent(failed); }),
      ctx_(ctx),
      who_(std::move(who)),
      slot_(std::move(slot)),
      id_(ctx.next_stream_id++) {
  // The connection stays open as a stream after its HTTP session has handed it over.
  ++ctx_.metrics.connections_open;
  if (const auto* strand = beast::get_lowest_layer(ws_).socket().get_executor().target<Strand>())
    strand_ = *strand;
}

WebsocketSession::~WebsocketSession() {
  finish();
  --ctx_.metrics.connections_open;
}

void WebsocketSession::run(beast::http::request<beast::http::string_body> request) {
  const auto& lim = ctx_.config.limits;
  ws_.set_option(
      websocket::stream_base::timeout{secs(lim.handshake_timeout_s), secs(lim.idle_timeout_s), true});
  ws_.set_option(websocket::stream_base::decorator(
      [](websocket::response_type& res) { res.set(beast::http::field::server, "telerobotd"); }));
  // The size limit is ours, not Beast's: Beast fails an oversized message by closing at
  // once (1009, no word to the client), so do_read reads at most one byte past the limit
  // and refuse_and_close answers a JSON error before closing with 1009.
  ws_.read_message_max(0);
  // Asio asks OpenSSL to free a connection's record buffers whenever they are empty, so a
  // stream that writes 100 records a second allocated and freed its 16 KB write buffer for
  // every one of them. A stream keeps them: 15-30 KB more per connection (scripts/bench-memory.sh).
  SSL_clear_mode(ssl_, SSL_MODE_RELEASE_BUFFERS);
  // From here on the connection's records are sent by the sink (the handshake is done and the
  // HTTP session has nothing unsent): the upgrade's answer first, then every message.
  sink_.attach(ssl_, weak_from_this());
  sink_.use_batch(ctx_.sends);  // telemetry through the batch, when there is one
  {
    // Telemetry, events and estop answers go out when written: Nagle's algorithm would hold a
    // message while the previous one's ACK (delayed by the client up to 40 ms) is outstanding.
    boost::system::error_code ec;
    beast::get_lowest_layer(ws_).socket().set_option(net::ip::tcp::no_delay(true), ec);
  }
  if (ctx_.config.stream.socket_send_buffer_bytes > 0) {
    boost::system::error_code ec;
    beast::get_lowest_layer(ws_).socket().set_option(
        net::socket_base::send_buffer_size(ctx_.config.stream.socket_send_buffer_bytes), ec);
  }
  if (slot_) {
    // Authenticated streams are never evicted; the slot's evict only matters should that change.
    slot_->set_evict([weak = weak_from_this()] {
      if (auto self = weak.lock()) self->close();
    });
  }
  auto req = std::make_shared<beast::http::request<beast::http::string_body>>(std::move(request));
  ws_.async_accept(*req, [self = shared_from_this(), req](beast::error_code ec) { self->on_accept(ec); });
}

void WebsocketSession::on_accept(beast::error_code ec) {
  if (ec) return fail(ec, "websocket accept");
  ws_.text(true);
  // A message is one frame whatever its size (one TLS record up to 16 KB), not 4 KB pieces.
  ws_.auto_fragment(false);
  const double rate = ctx_.hub.join(shared_from_this(), ctx_.config.stream.default_rate_hz, who_.session);
  joined_ = true;
  ++ctx_.metrics.streams_open;
  spdlog::info("stream {} opened by {} ({}) from {}", id_, who_.identity, to_string(who_.role),
               slot_ ? slot_->address() : std::string("?"));
  enqueue(Outgoing{false, std::make_shared<const std::string>(ctx_.api.hello(who_, rate))});
  do_read();
}

void WebsocketSession::do_read() {
  // Frame by frame, never more than one byte past the limit: memory stays bounded whatever
  // size a frame header announces.
  const std::size_t room = ctx_.config.limits.max_ws_message_bytes + 1 - buffer_.size();
  ws_.async_read_some(buffer_, room, [self = shared_from_this()](beast::error_code ec, std::size_t n) {
    self->on_read(ec, n);
  });
}

void WebsocketSession::on_read(beast::error_code ec, std::size_t) {
  if (ec) {
    fail(ec, "websocket read");
    return finish();
  }
  try {
    read_message();
  } catch (const std::exception& e) {
    // The last catch for this connection: it closes, nothing else is touched.
    spdlog::error("stream {} of {}: {}; closing it", id_, who_.identity, printable(e.what(), 200));
    beast::get_lowest_layer(ws_).cancel();
    finish();
  }
}

void WebsocketSession::read_message() {
  if (closing_) return;
  if (buffer_.size() > ctx_.config.limits.max_ws_message_bytes) {
    ++ctx_.metrics.ws_messages_too_large;
    return refuse_and_close("message_too_large",
                            "a stream message may have at most " +
                                std::to_string(ctx_.config.limits.max_ws_message_bytes) +
                                " bytes; the stream is closed (1009)",
                            websocket::close_code::too_big);
  }
  if (!ws_.is_message_done()) return do_read();
  ++ctx_.metrics.ws_messages_received;
  if (ws_.got_binary()) {
    return refuse_and_close("binary_not_supported",
                            "stream messages are JSON text; binary frames are refused and the stream is "
                            "closed (1003)",
                            websocket::close_code::unknown_data);
  }
  const std::string text = beast::buffers_to_string(buffer_.data());
  buffer_.consume(buffer_.size());
  std::string reply = ctx_.api.handle_stream_message(who_, id_, this, text);
  if (!reply.empty()) enqueue(Outgoing{false, std::make_shared<const std::string>(std::move(reply))});
  do_read();
}

void WebsocketSession::refuse_and_close(const std::string& error_code, const std::string& message,
                                        websocket::close_code code) {
  buffer_.consume(buffer_.size());
  spdlog::info("stream {} of {}: {}, closing ({})", id_, who_.identity, error_code, static_cast<int>(code));
  const nlohmann::json err{{"type", "error"}, {"error", {{"code", error_code}, {"message", message}}}};
  enqueue(Outgoing{false, std::make_shared<const std::string>(dump(err)), code});
  closing_ = true;
}

// The rest of a refused message may still be arriving: Beast's close reads and discards it
// while it waits for the peer's close frame (bounded by the handshake timeout).
void WebsocketSession::do_close_after_refusal(websocket::close_code code) {
  ws_.async_close(websocket::close_reason(code), [self = shared_from_this()](beast::error_code ec) {
    if (ec) fail(ec, "websocket close");
    self->finish();
  });
}

void WebsocketSession::send_telemetry(std::shared_ptr<const std::string> samples) {
  auto deliver = [self = shared_from_this(), s = std::move(samples)]() mutable {
    self->enqueue(Outgoing{true, std::move(s)});
  };
  // Deferred, not posted: called from the hub's flush on an I/O thread, the deliveries of a
  // flush wait in that thread's own queue until the flush returns, and are then run by it
  // one after another rather than each waking the other I/O thread (which would do one in a few
  // microseconds and sleep again, a wake-up per client).
  if (strand_)
    net::defer(*strand_, std::move(deliver));
  else
    net::defer(ws_.get_executor(), std::move(deliver));
}

void WebsocketSession::send_message(std::shared_ptr<const std::string> message) {
  net::post(ws_.get_executor(), [self = shared_from_this(), m = std::move(message)]() mutable {
    self->enqueue(Outgoing{false, std::move(m)});
  });
}

void WebsocketSession::close() {
  net::post(ws_.get_executor(), [self = shared_from_this()] {
    if (self->finished_ || self->closing_) return;
    self->closing_ = true;
    self->ws_.async_close(websocket::close_code::going_away, [self](beast::error_code ec) {
      if (ec) fail(ec, "websocket close");
    });
  });
}

void WebsocketSession::enqueue(Outgoing item) {
  if (finished_ || closing_) return;
  const std::size_t limit = ctx_.config.stream.send_buffer_limit_bytes;
  const std::size_t size = item.text->size() + (item.telemetry ? kTelemetryOverheadBytes : 0);
  if (item.telemetry) {
    // The client is behind: stale telemetry goes first, the newest is kept when it fits.
    for (auto it = queue_.begin(); queued_bytes_ + size > limit && it != queue_.end();) {
      if (it->telemetry) {
        queued_bytes_ -= it->text->size() + kTelemetryOverheadBytes;
        it = queue_.erase(it);
        ++dropped_;
        ++ctx_.metrics.ws_messages_dropped;
      } else {
        ++it;
      }
    }
    if (queued_bytes_ + size > limit) {
      ++dropped_;
      ++ctx_.metrics.ws_messages_dropped;
      return;
    }
  } else if (queued_bytes_ > 8 * limit) {
    // Not even events are read: the client is gone in all but name.
    spdlog::info("stream {}: closing a client that stopped reading", id_);
    beast::get_lowest_layer(ws_).cancel();
    return finish();
  }
  queued_bytes_ += size;
  queue_.push_back(std::move(item));
  if (!writing_) do_write();
}

void WebsocketSession::do_write() {
  // Telemetry and `dropped` notices are written here and now through the sink, one after
  // another; other messages (hello, replies, events, the last one before a close) through
  // Beast, whose completion comes back here. The sink keeps what the socket did not take, and
  // nothing more is written until it is sent (on_sink_sent): the queue is where a slow
  // client's telemetry waits and is dropped.
  while (true) {
    if (queue_.empty() || finished_) {
      writing_ = false;
      return;
    }
    writing_ = true;
    if (sink_.pending() > 0) return;  // on_sink_sent resumes
    close_after_current_ = websocket::close_code::none;
    Outgoing& front = queue_.front();
    const bool direct = front.telemetry && sink_.attached() && ws_.is_open();
    std::array<net::const_buffer, 3> buffers{};
    if (front.telemetry && dropped_ > 0) {
      notice_ = "{\"type\":\"dropped\",\"count\":" + std::to_string(dropped_) + "}";
      dropped_ = 0;
      if (direct) {
        if (!write_direct(notice_, {}, {})) return;
        continue;
      }
      buffers[0] = net::buffer(notice_);
    } else {
      current_ = std::move(front.text);
      if (front.telemetry) {
        // Room for the longest seq (20 digits).
        static_assert(kTelemetryPrefix.size() + 20 + kSamplesKey.size() <=
                      std::tuple_size_v<decltype(prefix_)>);
        char* p = prefix_.data();
        std::memcpy(p, kTelemetryPrefix.data(), kTelemetryPrefix.size());
        p += kTelemetryPrefix.size();
        p = std::to_chars(p, prefix_.data() + prefix_.size(), ++seq_).ptr;
        std::memcpy(p, kSamplesKey.data(), kSamplesKey.size());
        prefix_size_ = static_cast<std::size_t>(p + kSamplesKey.size() - prefix_.data());
        buffers = {net::buffer(prefix_.data(), prefix_size_), net::buffer(*current_), net::buffer("}", 1)};
        queued_bytes_ -= current_->size() + kTelemetryOverheadBytes;
      } else {
        buffers[0] = net::buffer(*current_);
        queued_bytes_ -= current_->size();
      }
      close_after_current_ = front.close_after;
      queue_.pop_front();
      if (direct) {
        const bool ok = write_direct({prefix_.data(), prefix_size_}, *current_, "}");
        current_.reset();  // the hub's text is not held past its write
        if (!ok) return;
        continue;
      }
    }
    beast_writing_ = true;
    ws_.async_write(
        buffers, [self = shared_from_this()](beast::error_code ec, std::size_t n) { self->on_write(ec, n); });
    return;
  }
}

bool WebsocketSession::write_direct(std::string_view prefix, std::string_view body, std::string_view suffix) {
  // One unmasked text frame (RFC 6455 5.2): FIN and opcode 1, then the payload length in 7,
  // 7+16 or 7+64 bits. Beast is not writing (writing_ covers its writes of our messages, and its
  // own pongs and close frames are single records), so the frame goes out whole between records.
  const std::size_t length = prefix.size() + body.size() + suffix.size();
  frame_.clear();
  frame_.push_back(static_cast<char>(0x81));
  if (length < 126) {
    frame_.push_back(static_cast<char>(length));
  } else if (length <= 0xffff) {
    frame_.push_back(static_cast<char>(126));
    frame_.push_back(static_cast<char>(length >> 8));
    frame_.push_back(static_cast<char>(length & 0xff));
  } else {
    frame_.push_back(static_cast<char>(127));
    for (int shift = 56; shift >= 0; shift -= 8)
      frame_.push_back(static_cast<char>((length >> shift) & 0xff));
  }
  frame_.append(prefix).append(body).append(suffix);
  sink_.batch_next(true);  // this frame's records may go with other streams' (send_batch.hpp)
  for (std::size_t done = 0; done < frame_.size();) {
    std::size_t n = 0;
    // A frame over 16 KB is several records: with Asio's partial-write mode each call writes one.
    if (SSL_write_ex(ssl_, frame_.data() + done, frame_.size() - done, &n) != 1 || n == 0) {
      ERR_clear_error();  // the thread's error queue serves every connection on it
      sink_.batch_next(false);
      spdlog::debug("stream {}: write failed, closing", id_);
      beast::get_lowest_layer(ws_).cancel();
      writing_ = false;
      finish();
      return false;
    }
    done += n;
  }
  sink_.batch_next(false);
  ++ctx_.metrics.ws_messages_sent;
  ctx_.metrics.ws_bytes_sent += length;                             // payload bytes, as Beast counts them
  if (frame_.capacity() > (64u << 10)) std::string().swap(frame_);  // not kept after a large message
  return true;
}

void WebsocketSession::on_sink_sent(bool failed) {
  if (failed) {
    if (finished_) return;
    spdlog::debug("stream {}: sending failed, closing", id_);
    beast::get_lowest_layer(ws_).cancel();
    writing_ = false;
    return finish();
  }
  // Beast's own write may be waiting on its completion (writing_ with Beast's op in flight):
  // only a sink backlog left over from a direct write resumes the queue here.
  if (writing_ && !beast_writing_) do_write();
}

void WebsocketSession::on_write(beast::error_code ec, std::size_t bytes) {
  beast_writing_ = false;
  if (ec) {
    fail(ec, "websocket write");
    writing_ = false;
    return finish();
  }
  current_.reset();  // the hub's text is not held past its write
  ++ctx_.metrics.ws_messages_sent;
  ctx_.metrics.ws_bytes_sent += bytes;
  if (close_after_current_ != websocket::close_code::none) {
    writing_ = false;
    return do_close_after_refusal(close_after_current_);
  }
  do_write();
}

void WebsocketSession::finish() {
  if (finished_) return;
  finished_ = true;
  // Bytes the client has not read are not waited for: the sink's wait (which holds this
  // session, its socket and up to 8 send-buffer limits of records) ends now.
  if (sink_.pending() > 0) beast::get_lowest_layer(ws_).cancel();
  queue_.clear();
  queued_bytes_ = 0;
  if (!joined_) return;
  ctx_.hub.leave(this);
  --ctx_.metrics.streams_open;
  ctx_.watchdog.stream_closed(id_);
  spdlog::info("stream {} of {} closed", id_, who_.identity);
}

}  // namespace telerobot::server
