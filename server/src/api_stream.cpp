// The stream's client→server messages: subscribe, increment, heartbeat, estop (API.md "Stream").
#include <spdlog/spdlog.h>

#include <cmath>
#include <span>
#include <string>

#include "api.hpp"
#include "json_body.hpp"
#include "live_watchdog.hpp"
#include "stream_hub.hpp"
#include "telerobot/wire/json_io.hpp"

namespace telerobot::server {

using nlohmann::json;

namespace {

// `seq` is echoed only when it is what it should be, a non-negative integer: anything else
// a client puts there (a string of any bytes, a deep object) is not sent back.
std::string stream_error(const std::optional<uint64_t>& seq, const std::string& code,
                         const std::string& message) {
  json j{{"type", "error"}, {"error", {{"code", code}, {"message", message}}}};
  if (seq) j["seq"] = *seq;
  return dump(j);
}

}  // namespace

// One client→server message on its way to its handler.
struct Api::StreamMessage {
  const Principal& who;
  uint64_t stream_id;
  const StreamClient* client;
  const json& msg;
  const std::optional<uint64_t>& seq;  // echoed in errors when valid
};

// The stream's routing table: message type → handler. Its order is the order of the
// unknown_type message's list.
struct Api::StreamRoute {
  std::string_view type;
  StreamHandler handler;
};

std::span<const Api::StreamRoute> Api::stream_routes() {
  static const StreamRoute kRoutes[] = {
      {"subscribe", &Api::stream_subscribe},
      {"increment", &Api::stream_increment},
      {"heartbeat", &Api::stream_heartbeat},
      {"estop", &Api::stream_estop},
  };
  return kRoutes;
}

std::string Api::hello(const Principal& who, double rate_hz) const {
  return dump(json{{"type", "hello"},
                   {"identity", who.identity},
                   {"role", to_string(who.role)},
                   {"rate_hz", rate_hz},
                   {"control_rate_hz", hub_.control_rate_hz()},
                   {"lock", lock_json()}});
}

std::string Api::handle_stream_message(const Principal& who, uint64_t stream_id, const StreamClient* client,
                                       std::string_view text) noexcept {
  std::optional<uint64_t> seq;
  try {
    const json msg = parse_json(text, config_.limits.max_json_depth);
    if (!msg.is_object())
      throw Error(ErrorKind::invalid, "invalid_message", "a stream message must be a JSON object");
    if (auto it = msg.find("seq"); it != msg.end() && it->is_number_unsigned()) seq = it->get<uint64_t>();
    auto type_it = msg.find("type");
    if (type_it == msg.end() || !type_it->is_string())
      throw Error(ErrorKind::invalid, "invalid_field", "type: a string is required");
    const std::string& type = type_it->get_ref<const std::string&>();

    for (const StreamRoute& row : stream_routes())
      if (row.type == type) return (this->*row.handler)(StreamMessage{who, stream_id, client, msg, seq});
    std::string known;
    for (const StreamRoute& row : stream_routes())
      known += (known.empty() ? "" : ", ") + std::string(row.type);
    throw Error(ErrorKind::invalid, "unknown_type",
                "unknown message type '" + printable(type) + "' (" + known + ")");
  } catch (const Error& e) {
    return stream_error(seq, e.code(), e.what());
  } catch (const std::exception& e) {
    // One bad message never kills the stream: answer it and go on.
    spdlog::error("stream {}: {}", stream_id, printable(e.what(), 200));
    try {
      return stream_error(seq, "internal", "the server failed on this message");
    } catch (...) {
    }
  } catch (...) {
  }
  return R"({"type":"error","error":{"code":"internal","message":"the server failed on this message"}})";
}

std::string Api::stream_estop(const StreamMessage& m) {
  if (m.who.role != Role::operator_)
    return stream_error(m.seq, "forbidden",
                        "estop needs the operator role; " + m.who.identity + " is an observer");
  // The line goes up first; the `estop` event follows from the loop. (Should the loop
  // take it between these two lines, the client hears of the estop twice.)
  controller_.estop();
  const bool already = controller_.state().controller == control::ControllerState::estop;
  spdlog::warn("estop by {} (stream {})", m.who.identity, m.stream_id);
  if (already)
    return dump(json{{"type", "event"},
                     {"event", "estop"},
                     {"motion_id", nullptr},
                     {"message", "emergency stop: already in emergency stop; reset to continue"}});
  return {};
}

std::string Api::stream_heartbeat(const StreamMessage& m) {
  // Only the operator who holds the lock keeps the watchdog fed.
  if (m.who.role == Role::operator_ && lock_.renew_if_holder(m.who.identity))
    watchdog_.note_activity(m.stream_id);
  return {};
}

std::string Api::stream_subscribe(const StreamMessage& m) {
  auto r = m.msg.find("rate_hz");
  if (r == m.msg.end() || !r->is_number() || !std::isfinite(r->get<double>()) || r->get<double>() <= 0.0)
    throw Error(ErrorKind::invalid, "invalid_field", "rate_hz: a number above 0 is required");
  const double rate = hub_.set_rate(m.client, r->get<double>());
  return dump(json{{"type", "subscribed"}, {"rate_hz", rate}});
}

std::string Api::stream_increment(const StreamMessage& m) {
  if (m.who.role != Role::operator_)
    return stream_error(m.seq, "forbidden",
                        "increments need the operator role; " + m.who.identity + " is an observer");
  if (!increments_.allow(m.who.identity))
    return stream_error(m.seq, "rate_limited", "too many increments per second");
  json body = m.msg;
  body.erase("type");
  const auto inc = wire::increment_from_json(body, controller_.bounds());
  const auto ack = controller_.submit_increment(inc, [&] {
    lock_.require(m.who.identity);
    watchdog_.note_activity(m.stream_id);
  });
  return dump(json{{"type", "ack"}, {"seq", ack.seq}, {"queued", ack.queued}});
}

}  // namespace telerobot::server
