// The routes that move the arm or plan: plans, motions, increments, stop, reset, estop.
#include <spdlog/spdlog.h>

#include "api.hpp"
#include "api_call.hpp"
#include "json_body.hpp"
#include "live_watchdog.hpp"
#include "telerobot/wire/json_io.hpp"

namespace telerobot::server {

using nlohmann::json;

Api::Answer Api::get_motions(const CallPtr& call, std::string_view) {
  authenticate(*call, false);
  json list = json::array();
  for (const auto& info : controller_.motions()) list.push_back(wire::to_json(info));
  return json_response(200, {{"motions", list}});
}

Api::Answer Api::post_motion(const CallPtr& call, std::string_view) {
  const Principal who = authenticate(*call, true);
  command_gate(who, false);
  auto request =
      wire::motion_request_from_json(body_json(call->req, false), controller_.robot(), controller_.bounds());
  lock_.require(who.identity);  // early, for a quick answer; checked again at the start
  offload(call, [this, who, request = std::move(request)] {
    // Planning takes a while: the lock may have moved meanwhile. The gate checks it again
    // under the controller's lock, atomically with the start.
    const auto info = controller_.start_motion(request, [&] { lock_.require(who.identity); });
    auto r = json_response(201, wire::to_json(info));
    r.headers.emplace_back("Location", "/api/v1/motions/" + info.id);
    return r;
  });
  return std::nullopt;
}

control::MotionInfo Api::existing_motion(const Call& call, std::string_view id) const {
  authenticate(call, false);
  auto info = controller_.motion(std::string(id));
  if (!info) throw Error(ErrorKind::not_found, "motion_not_found", "no motion with id " + std::string(id));
  return std::move(*info);
}

Api::Answer Api::get_motion(const CallPtr& call, std::string_view id) {
  return json_response(200, wire::to_json(existing_motion(*call, id)));
}

Api::Answer Api::get_record(const CallPtr& call, std::string_view id) {
  return record_csv(std::string(id), existing_motion(*call, id));
}

ApiResponse Api::record_csv(const std::string& id, const control::MotionInfo& info) {
  // No file operation here, on the I/O thread: the session opens and reads the file on the
  // disk's threads, and answers 404 with this if it is not there.
  const auto record = controller_.record_path(id);
  const std::string missing = "motion " + id + " has no record (retention may have removed it)";
  if (!record) throw Error(ErrorKind::not_found, "record_not_found", missing);
  ApiResponse r;
  r.content_type = "text/csv; charset=utf-8";
  r.file = *record;  // streamed from the file in chunks, never read whole into memory
  r.file_missing_code = "record_not_found";
  r.file_missing_message = missing;
  if (!info.record_error.empty()) {
    // Writing it failed: the whole rows it has, and why it ends early (ASCII, our text and
    // strerror's).
    r.file_whole_rows = true;
    r.headers.emplace_back("X-Record-Complete", "false");
    r.headers.emplace_back("X-Record-Error", info.record_error);
  } else if (info.status == control::MotionStatus::running || info.status == control::MotionStatus::queued) {
    // Still being written: the complete rows written so far.
    r.file_whole_rows = true;
    r.headers.emplace_back("X-Record-Complete", "false");
  } else {
    r.headers.emplace_back("X-Record-Complete", "true");
  }
  r.headers.emplace_back("Cache-Control", "no-store");
  return r;
}

Api::Answer Api::post_estop(const CallPtr& call, std::string_view) {
  // Anyone who may operate may always stop the robot: no lock, no rate limit, body
  // ignored. The loop's estop line goes up before anything else is done.
  const Principal who = authenticate(*call, true);
  controller_.estop();
  const uint64_t cycle = controller_.loop_cycle();
  spdlog::warn("estop by {}", who.identity);
  // Answer with the state that shows it, once the loop has taken it (next cycle).
  reply_when_taken(call, [this, cycle] {
    json j = state_json();
    j["requested_at_cycle"] = cycle;
    return json_response(200, j);
  });
  return std::nullopt;
}

Api::Answer Api::post_plan(const CallPtr& call, std::string_view) {
  const Principal who = authenticate(*call, true);
  command_gate(who, false);
  auto request =
      wire::motion_request_from_json(body_json(call->req, false), controller_.robot(), controller_.bounds());
  offload(call, [this, request = std::move(request)] {
    return json_response(200, wire::to_json(controller_.plan(request)));
  });
  return std::nullopt;
}

Api::Answer Api::post_increment(const CallPtr& call, std::string_view) {
  const Principal who = authenticate(*call, true);
  if (!increments_.allow(who.identity))
    throw HttpError{429, "rate_limited", "too many increments per second"};
  const auto inc = wire::increment_from_json(body_json(call->req, false), controller_.bounds());
  const auto ack = controller_.submit_increment(inc, [&] {
    lock_.require(who.identity);
    watchdog_.note_activity(0);
  });
  return json_response(202, {{"seq", ack.seq}, {"queued", ack.queued}});
}

Api::Answer Api::post_heartbeat(const CallPtr& call, std::string_view) {
  const Principal who = authenticate(*call, true);
  lock_.require(who.identity);
  watchdog_.note_activity(0);
  return json_response(200, {{"status", "ok"}});
}

Api::Answer Api::post_stop(const CallPtr& call, std::string_view) {
  command_gate(authenticate(*call, true), true);
  body_json(call->req, true);
  controller_.stop();
  return json_response(200, state_json());
}

Api::Answer Api::post_reset(const CallPtr& call, std::string_view) {
  command_gate(authenticate(*call, true), true);
  body_json(call->req, true);
  controller_.reset();
  // The loop leaves estop at its next cycle; answer with the state that shows it.
  reply_when_taken(call, [this] { return json_response(200, state_json()); });
  return std::nullopt;
}

}  // namespace telerobot::server
