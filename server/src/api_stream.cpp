// The stream's client→server messages: subscribe, increment, heartbeat (API.md "Stream").
#include <cmath>

#include "api.hpp"
#include "json_body.hpp"
#include "live_watchdog.hpp"
#include "stream_hub.hpp"
#include "telerobot/control/json_io.hpp"

namespace telerobot::server {

using nlohmann::json;

namespace {

std::string stream_error(const std::optional<json>& seq, const std::string& code,
                         const std::string& message) {
  json j{{"type", "error"}, {"error", {{"code", code}, {"message", message}}}};
  if (seq) j["seq"] = *seq;
  return j.dump();
}

}  // namespace

std::string Api::hello(const Principal& who, double rate_hz) const {
  return json{{"type", "hello"},
              {"identity", who.identity},
              {"role", to_string(who.role)},
              {"rate_hz", rate_hz},
              {"control_rate_hz", hub_.control_rate_hz()},
              {"lock", lock_json()}}
      .dump();
}

std::string Api::handle_stream_message(const Principal& who, uint64_t stream_id, const StreamClient* client,
                                       std::string_view text) {
  std::optional<json> seq;
  try {
    const json msg = parse_json(text, config_.limits.max_json_depth);
    if (!msg.is_object())
      throw Error(ErrorKind::invalid, "invalid_message", "a stream message must be a JSON object");
    if (auto it = msg.find("seq"); it != msg.end()) seq = *it;
    auto type_it = msg.find("type");
    if (type_it == msg.end() || !type_it->is_string())
      throw Error(ErrorKind::invalid, "invalid_field", "type: a string is required");
    const std::string type = type_it->get<std::string>();

    if (type == "heartbeat") {
      if (who.role == Role::operator_) watchdog_.note_activity(stream_id);
      return {};
    }
    if (type == "subscribe") {
      auto r = msg.find("rate_hz");
      if (r == msg.end() || !r->is_number() || !std::isfinite(r->get<double>()) || r->get<double>() <= 0.0)
        throw Error(ErrorKind::invalid, "invalid_field", "rate_hz: a number above 0 is required");
      const double rate = hub_.set_rate(client, r->get<double>());
      return json{{"type", "subscribed"}, {"rate_hz", rate}}.dump();
    }
    if (type == "increment") {
      if (who.role != Role::operator_)
        return stream_error(seq, "forbidden",
                            "increments need the operator role; " + who.identity + " is an observer");
      if (!increments_.allow(who.identity))
        return stream_error(seq, "rate_limited", "too many increments per second");
      json body = msg;
      body.erase("type");
      const auto inc = control::increment_from_json(body);
      lock_.require(who.identity);
      watchdog_.note_activity(stream_id);
      const auto ack = controller_.submit_increment(inc);
      return json{{"type", "ack"}, {"seq", ack.seq}, {"queued", ack.queued}}.dump();
    }
    throw Error(ErrorKind::invalid, "unknown_type", "unknown message type '" + type + "'");
  } catch (const Error& e) {
    return stream_error(seq, e.code(), e.what());
  } catch (const std::exception& e) {
    // One bad message never kills the stream: answer it and go on.
    return stream_error(seq, "internal", std::string("the server failed on this message: ") + e.what());
  }
}

}  // namespace telerobot::server
