#include "api.hpp"

#include <spdlog/spdlog.h>

#include <chrono>
#include <fstream>
#include <sstream>
#include <thread>

#include "json_body.hpp"
#include "live_watchdog.hpp"
#include "metrics.hpp"
#include "stream_hub.hpp"
#include "telerobot/control/json_io.hpp"

namespace telerobot::server {

using nlohmann::json;

namespace {

// A refusal that is not one of the controller's ErrorKinds (401, 403, 405, 429).
struct HttpError {
  int status;
  std::string code;
  std::string message;
};

ApiResponse json_response(int status, const json& body) {
  ApiResponse r;
  r.status = status;
  r.body = body.dump();
  return r;
}

ApiResponse error_response(int status, const std::string& code, const std::string& message) {
  ApiResponse r;
  r.status = status;
  r.body = error_json(code, message);
  if (status == 401) r.headers.emplace_back("WWW-Authenticate", "Bearer realm=\"telerobot\"");
  return r;
}

std::string_view strip_query(std::string_view target) {
  auto q = target.find_first_of("?#");
  return q == std::string_view::npos ? target : target.substr(0, q);
}

[[noreturn]] void method_not_allowed(const std::string& allow) {
  throw HttpError{405, "method_not_allowed", "this route accepts " + allow};
}

bool valid_motion_id(std::string_view id) {
  if (id.empty() || id.size() > 64) return false;
  for (char c : id)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_')) return false;
  return true;
}

// A small fixed set of labels for the latency histogram: never the raw path, so that a
// stranger's made-up URLs cannot grow the metrics.
const char* route_class(std::string_view path) {
  if (path == "/api/v1/health") return "health";
  if (path == "/api/v1/login" || path == "/api/v1/logout" || path == "/api/v1/session") return "session";
  if (path == "/api/v1/robot" || path == "/api/v1/state") return "state";
  if (path == "/api/v1/lock") return "lock";
  if (path == "/api/v1/plans") return "plans";
  if (path == "/api/v1/motions") return "motions";
  if (path.starts_with("/api/v1/motions/")) return path.ends_with("/record.csv") ? "record" : "motion";
  if (path == "/api/v1/increments" || path == "/api/v1/heartbeat") return "increments";
  if (path == "/api/v1/stop" || path == "/api/v1/reset" || path == "/api/v1/estop") return "stop";
  if (path == "/metrics") return "metrics";
  if (path.starts_with("/api/")) return "other";
  return "static";
}

const char* kCsp =
    "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; "
    "connect-src 'self'; worker-src 'self' blob:; object-src 'none'; base-uri 'none'; form-action 'self'; "
    "frame-ancestors 'none'";

}  // namespace

Api::Api(const ServerConfig& config, control::ControllerApi& controller, Auth& auth, OperatorLock& lock,
         Metrics& metrics, StreamHub& hub, LiveWatchdog& watchdog)
    : config_(config),
      controller_(controller),
      auth_(auth),
      lock_(lock),
      metrics_(metrics),
      hub_(hub),
      watchdog_(watchdog),
      static_(config.resolve(config.web_root)),
      commands_(config.limits.commands_per_s, config.limits.command_burst),
      increments_(config.limits.increments_per_s, config.limits.increment_burst) {}

void Api::set_own_origins(std::vector<std::string> origins) {
  origins_ = std::move(origins);
  for (const auto& o : config_.allowed_origins) origins_.push_back(o);
}

bool Api::origin_allowed(const std::string& origin) const {
  for (const auto& o : origins_)
    if (o == origin) return true;
  return false;
}

json Api::lock_json() const {
  const LockView v = lock_.view();
  return json{{"holder", v.holder ? json(*v.holder) : json(nullptr)}, {"expires_in_s", v.expires_in_s}};
}

json Api::state_json() const {
  const auto s = controller_.state();
  json j = control::to_json(s);
  j["lock"] = lock_json();
  return j;
}

Principal Api::authenticate(const ApiRequest& req, bool want_operator) {
  std::optional<Principal> who;
  constexpr std::string_view kBearer = "Bearer ";
  if (!req.authorization.empty()) {
    if (auth_.blocked(req.remote_address))
      throw HttpError{429, "too_many_attempts", "too many failed logins from this address; wait a minute"};
    if (req.authorization.compare(0, kBearer.size(), kBearer) != 0)
      throw HttpError{401, "bad_token", "the Authorization header must be 'Bearer TOKEN'"};
    who = auth_.check_token(req.authorization.substr(kBearer.size()));
    if (!who) {
      auth_.note_failure(req.remote_address);
      throw HttpError{401, "bad_token", "the bearer token is not valid"};
    }
  } else if (!req.cookie.empty()) {
    who = auth_.check_cookie_header(req.cookie);
    // Cookies ride along on cross-site requests; a browser names the page's origin, and a
    // page of another origin may not act with this session.
    if (who && req.method != "GET" && !req.origin.empty() && !origin_allowed(req.origin))
      throw HttpError{403, "origin_not_allowed", "requests from origin " + req.origin + " are not allowed"};
  }
  if (!who)
    throw HttpError{
        401, "unauthorized",
        "this route needs a token: send 'Authorization: Bearer TOKEN' or log in (POST /api/v1/login)"};
  if (want_operator && who->role != Role::operator_)
    throw HttpError{403, "forbidden",
                    "this route needs the operator role; " + who->identity + " is an observer"};
  return *who;
}

void Api::command_gate(const Principal& who, bool needs_lock) {
  if (!commands_.allow(who.identity))
    throw HttpError{429, "rate_limited", "too many commands per second; slow down"};
  if (needs_lock) lock_.require(who.identity);
}

json Api::body_json(const ApiRequest& req, bool allow_empty) const {
  if (allow_empty && req.body.find_first_not_of(" \t\r\n") == std::string::npos) return json::object();
  json j = parse_json(req.body, config_.limits.max_json_depth);
  if (!j.is_object()) throw Error(ErrorKind::invalid, "invalid_body", "the body must be a JSON object");
  return j;
}

ApiResponse Api::handle(const ApiRequest& req) {
  const auto started = std::chrono::steady_clock::now();
  const std::string_view path = strip_query(req.target);
  ApiResponse r;
  try {
    r = route(req, path);
  } catch (const HttpError& e) {
    r = error_response(e.status, e.code, e.message);
  } catch (const Error& e) {
    r = error_response(http_status(e.kind()), e.code(), e.what());
  } catch (const std::exception& e) {
    spdlog::error("{} {}: {}", req.method, req.target, e.what());
    r = error_response(500, "internal", "the server failed to answer this request");
  }
  if (r.content_type.starts_with("application/json") && r.file.empty())
    r.headers.emplace_back("Cache-Control", "no-store");
  metrics_.count_request(r.status);
  metrics_.observe_request_duration(
      route_class(path), std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count());
  return r;
}

ApiResponse Api::route(const ApiRequest& req, std::string_view path) {
  if (path.starts_with("/api/")) return route_api(req, path);
  if (path == "/metrics") {
    if (req.method != "GET") method_not_allowed("GET");
    authenticate(req, false);
    ApiResponse r;
    r.content_type = "text/plain; version=0.0.4; charset=utf-8";
    r.body = metrics_.render(controller_.metrics());
    return r;
  }
  return static_file(req, path);
}

ApiResponse Api::static_file(const ApiRequest& req, std::string_view path) {
  if (req.method != "GET") method_not_allowed("GET");
  auto f = static_.resolve(path);
  if (!f) throw Error(ErrorKind::not_found, "not_found", "no such page or file");
  ApiResponse r;
  r.content_type = f->content_type;
  r.file = f->path;
  r.headers.emplace_back("Cache-Control", "no-cache");
  if (r.content_type.starts_with("text/html")) r.headers.emplace_back("Content-Security-Policy", kCsp);
  return r;
}

ApiResponse Api::route_api(const ApiRequest& req, std::string_view path) {
  const std::string& m = req.method;
  if (path == "/api/v1/health") {
    if (m != "GET") method_not_allowed("GET");
    return json_response(200, {{"status", "ok"}});
  }
  if (path == "/api/v1/login") {
    if (m != "POST") method_not_allowed("POST");
    return login(req);
  }
  if (path == "/api/v1/logout") {
    if (m != "POST") method_not_allowed("POST");
    auth_.drop_session_from_cookie_header(req.cookie);
    auto r = json_response(200, {{"status", "ok"}});
    r.headers.emplace_back("Set-Cookie", std::string(Auth::kCookieName) +
                                             "=; Path=/; Max-Age=0; HttpOnly; Secure; SameSite=Strict");
    return r;
  }
  if (path == "/api/v1/session") {
    if (m != "GET") method_not_allowed("GET");
    const Principal who = authenticate(req, false);
    return json_response(200, {{"identity", who.identity}, {"role", to_string(who.role)}});
  }
  if (path == "/api/v1/robot") {
    if (m != "GET") method_not_allowed("GET");
    authenticate(req, false);
    return json_response(200, control::robot_to_json(controller_.robot()));
  }
  if (path == "/api/v1/state") {
    if (m != "GET") method_not_allowed("GET");
    authenticate(req, false);
    return json_response(200, state_json());
  }
  if (path == "/api/v1/lock") {
    if (m != "POST" && m != "DELETE") method_not_allowed("POST, DELETE");
    const Principal who = authenticate(req, true);
    command_gate(who, false);
    if (m == "DELETE") {
      lock_.release(who.identity);
      return json_response(200, lock_json());
    }
    const json body = body_json(req, true);
    std::optional<double> lease;
    if (auto it = body.find("lease_s"); it != body.end()) {
      if (!it->is_number())
        throw Error(ErrorKind::invalid, "invalid_field", "lease_s must be a number of seconds");
      lease = it->get<double>();
    }
    lock_.acquire(who.identity, lease);
    return json_response(200, lock_json());
  }
  if (path == "/api/v1/plans") {
    if (m != "POST") method_not_allowed("POST");
    const Principal who = authenticate(req, true);
    command_gate(who, false);
    const auto request = control::motion_request_from_json(body_json(req, false), controller_.robot());
    return json_response(200, control::to_json(controller_.plan(request)));
  }
  if (path == "/api/v1/motions" || path.starts_with("/api/v1/motions/"))
    return motions_route(req, path.substr(std::string_view("/api/v1/motions").size()));
  if (path == "/api/v1/increments") {
    if (m != "POST") method_not_allowed("POST");
    const Principal who = authenticate(req, true);
    if (!increments_.allow(who.identity))
      throw HttpError{429, "rate_limited", "too many increments per second"};
    const auto inc = control::increment_from_json(body_json(req, false));
    lock_.require(who.identity);
    watchdog_.note_activity(0);
    const auto ack = controller_.submit_increment(inc);
    return json_response(202, {{"seq", ack.seq}, {"queued", ack.queued}});
  }
  if (path == "/api/v1/heartbeat") {
    if (m != "POST") method_not_allowed("POST");
    const Principal who = authenticate(req, true);
    lock_.require(who.identity);
    watchdog_.note_activity(0);
    return json_response(200, {{"status", "ok"}});
  }
  if (path == "/api/v1/stop" || path == "/api/v1/reset") {
    if (m != "POST") method_not_allowed("POST");
    const Principal who = authenticate(req, true);
    command_gate(who, true);
    body_json(req, true);
    if (path == "/api/v1/stop") {
      controller_.stop();
    } else {
      controller_.reset();
      // The loop leaves estop at its next cycle; answer with the state that shows it.
      for (int i = 0; i < 40; ++i) {
        const auto c = controller_.state().controller;
        if (c != control::ControllerState::estop && c != control::ControllerState::fault) break;
        std::this_thread::sleep_for(std::chrono::microseconds(500));
      }
    }
    return json_response(200, state_json());
  }
  if (path == "/api/v1/estop") {
    if (m != "POST") method_not_allowed("POST");
    // Anyone who may operate may always stop the robot: no lock, no rate limit, body ignored.
    const Principal who = authenticate(req, true);
    // The loop's own cycle counter (state().cycle lags by the publisher's batch).
    const uint64_t cycle = controller_.metrics().cycles;
    controller_.estop();
    spdlog::warn("estop by {}", who.identity);
    // The loop takes it at its next cycle; answer with the state that shows it.
    for (int i = 0; i < 40 && controller_.state().controller != control::ControllerState::estop; ++i)
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    json j = state_json();
    j["requested_at_cycle"] = cycle;
    return json_response(200, j);
  }
  throw Error(ErrorKind::not_found, "not_found", "no such route: " + std::string(path));
}

ApiResponse Api::motions_route(const ApiRequest& req, std::string_view rest) {
  const std::string& m = req.method;
  if (rest.empty()) {
    if (m == "GET") {
      authenticate(req, false);
      json list = json::array();
      for (const auto& info : controller_.motions()) list.push_back(control::to_json(info));
      return json_response(200, {{"motions", list}});
    }
    if (m != "POST") method_not_allowed("GET, POST");
    const Principal who = authenticate(req, true);
    command_gate(who, false);
    const auto request = control::motion_request_from_json(body_json(req, false), controller_.robot());
    lock_.require(who.identity);
    const auto info = controller_.start_motion(request);
    auto r = json_response(201, control::to_json(info));
    r.headers.emplace_back("Location", "/api/v1/motions/" + info.id);
    return r;
  }
  rest.remove_prefix(1);  // '/'
  const auto slash = rest.find('/');
  const std::string id(rest.substr(0, slash));
  const std::string_view tail = slash == std::string_view::npos ? std::string_view() : rest.substr(slash);
  if (!valid_motion_id(id) || (!tail.empty() && tail != "/record.csv"))
    throw Error(ErrorKind::not_found, "not_found", "no such route");
  if (m != "GET") method_not_allowed("GET");
  authenticate(req, false);
  const auto info = controller_.motion(id);
  if (!info) throw Error(ErrorKind::not_found, "motion_not_found", "no motion with id " + id);
  if (tail.empty()) return json_response(200, control::to_json(*info));

  const auto record = controller_.record_path(id);
  std::error_code ec;
  if (!record || !std::filesystem::is_regular_file(*record, ec))
    throw Error(ErrorKind::not_found, "record_not_found",
                "motion " + id + " has no record (retention may have removed it)");
  ApiResponse r;
  r.content_type = "text/csv; charset=utf-8";
  if (info->status == control::MotionStatus::running || info->status == control::MotionStatus::queued) {
    // Still being written: answer the complete rows written so far.
    std::ifstream in(*record, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    r.body = ss.str();
    if (auto nl = r.body.rfind('\n'); nl != std::string::npos) r.body.resize(nl + 1);
    r.headers.emplace_back("X-Record-Complete", "false");
  } else {
    r.file = *record;
    r.headers.emplace_back("X-Record-Complete", "true");
  }
  r.headers.emplace_back("Cache-Control", "no-store");
  return r;
}

ApiResponse Api::login(const ApiRequest& req) {
  if (auth_.blocked(req.remote_address))
    throw HttpError{429, "too_many_attempts", "too many failed logins from this address; wait a minute"};
  const json body = body_json(req, false);
  auto it = body.find("token");
  if (it == body.end() || !it->is_string())
    throw Error(ErrorKind::invalid, "invalid_field", "token: a string is required");
  const auto who = auth_.check_token(it->get<std::string>());
  if (!who) {
    auth_.note_failure(req.remote_address);
    throw HttpError{401, "bad_token", "the token is not valid"};
  }
  if (!req.origin.empty() && !origin_allowed(req.origin))
    throw HttpError{403, "origin_not_allowed", "logins from origin " + req.origin + " are not allowed"};
  const std::string cookie = auth_.create_session(*who);
  auto r = json_response(200, {{"identity", who->identity}, {"role", to_string(who->role)}});
  r.headers.emplace_back("Set-Cookie", std::string(Auth::kCookieName) + "=" + cookie + "; Path=/; Max-Age=" +
                                           std::to_string(static_cast<long>(config_.session_ttl_s)) +
                                           "; HttpOnly; Secure; SameSite=Strict");
  return r;
}

std::variant<Principal, ApiResponse> Api::authorize_stream(const ApiRequest& req) {
  ApiResponse r;
  try {
    Principal who = authenticate(req, false);
    if (who.via_cookie && (req.origin.empty() || !origin_allowed(req.origin)))
      throw HttpError{
          403, "origin_not_allowed",
          "a cookie-authenticated stream must come from the server's own origin or an allowed one"};
    metrics_.count_request(101);
    return who;
  } catch (const HttpError& e) {
    r = error_response(e.status, e.code, e.message);
  } catch (const Error& e) {
    r = error_response(http_status(e.kind()), e.code(), e.what());
  }
  metrics_.count_request(r.status);
  return r;
}

}  // namespace telerobot::server
