#include "api.hpp"

#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>

#include "api_call.hpp"
#include "disk_pool.hpp"
#include "json_body.hpp"
#include "live_watchdog.hpp"
#include "metrics.hpp"
#include "stream_hub.hpp"
#include "telerobot/wire/json_io.hpp"
#include "worker.hpp"

namespace telerobot::server {

using nlohmann::json;

namespace {

std::string_view strip_query(std::string_view target) {
  auto q = target.find_first_of("?#");
  return q == std::string_view::npos ? target : target.substr(0, q);
}

const char* kCsp =
    "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; "
    "connect-src 'self'; worker-src 'self' blob:; object-src 'none'; base-uri 'none'; form-action 'self'; "
    "frame-ancestors 'none'";
// The fleet page talks MQTT over secure WebSockets to a broker on another port or host.
const char* kFleetCsp =
    "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; "
    "connect-src 'self' wss:; worker-src 'self' blob:; object-src 'none'; base-uri 'none'; "
    "form-action 'self'; frame-ancestors 'none'";

bool is_safe_method(const std::string& m) {
  return m == "GET" || m == "HEAD";
}

}  // namespace

ApiResponse json_response(int status, const json& body) {
  ApiResponse r;
  r.status = status;
  r.body = dump(body);
  return r;
}

ApiResponse error_response(int status, const std::string& code, const std::string& message) noexcept {
  ApiResponse r;
  r.status = status;
  r.body = error_json(code, message);
  try {
    if (status == 401) r.headers.emplace_back("WWW-Authenticate", "Bearer realm=\"telerobot\"");
    if (status == 503) r.headers.emplace_back("Retry-After", "1");
  } catch (...) {
  }
  return r;
}

ApiResponse error_response(const HttpError& e) noexcept {
  ApiResponse r = error_response(e.status, e.code, e.message);
  try {
    if (!e.allow.empty()) r.headers.emplace_back("Allow", e.allow);
  } catch (...) {
  }
  return r;
}

void method_not_allowed(const std::string& allow) {
  // HEAD is answered wherever GET is (http_session.cpp).
  const bool get = (", " + allow + ",").find(", GET,") != std::string::npos;
  throw HttpError{405, "method_not_allowed", "this route accepts " + allow, get ? allow + ", HEAD" : allow};
}

Api::Api(const ServerConfig& config, control::ControllerApi& controller, Auth& auth, OperatorLock& lock,
         Metrics& metrics, StreamHub& hub, LiveWatchdog& watchdog, Worker& worker, DiskPool& disk)
    : config_(config),
      controller_(controller),
      auth_(auth),
      lock_(lock),
      metrics_(metrics),
      hub_(hub),
      watchdog_(watchdog),
      worker_(worker),
      disk_(disk),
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
  json j = wire::to_json(s);
  j["lock"] = lock_json();
  return j;
}

Api::Credentials Api::identify(const ApiRequest& req) {
  Credentials c;
  constexpr std::string_view kBearer = "Bearer ";
  if (!req.authorization.empty()) {
    // The token is checked first: a valid one is served whatever failed before it from the
    // same address (the operator's own browser may have been made to send bad ones).
    if (req.authorization.compare(0, kBearer.size(), kBearer) == 0)
      c.who = auth_.check_token(req.authorization.substr(kBearer.size()));
    if (!c.who) {
      c.bad_token = true;
      c.blocked = auth_.blocked(req.remote_address);
      auth_.note_failure(req.remote_address);
    }
  } else if (!req.cookie.empty()) {
    c.who = auth_.check_cookie_header(req.cookie);
  }
  return c;
}

Principal Api::authenticate(const Call& call, bool want_operator) const {
  const ApiRequest& req = call.req;
  const Credentials& c = call.cred;
  if (!c.who) {
    if (c.bad_token) {
      // Only invalid credentials are ever limited; tokens are long and random, so the
      // limit slows a guesser without locking the rightful operator out.
      if (c.blocked)
        throw HttpError{429, "too_many_attempts", "too many invalid tokens from this address; wait a minute"};
      throw HttpError{401, "bad_token", "the bearer token is not valid (send 'Authorization: Bearer TOKEN')"};
    }
    throw HttpError{
        401, "unauthorized",
        "this route needs a token: send 'Authorization: Bearer TOKEN' or log in (POST /api/v1/login)"};
  }
  const Principal& who = *c.who;
  // Cookies ride along on cross-site requests. A write made with a cookie must name an
  // allowed origin (browsers send Origin on every POST), or at least say it is same-origin.
  if (who.via_cookie && !is_safe_method(req.method)) {
    const bool same_site = req.origin.empty() && req.sec_fetch_site == "same-origin";
    if (!same_site && (req.origin.empty() || !origin_allowed(req.origin)))
      throw HttpError{403, "origin_not_allowed",
                      req.origin.empty()
                          ? "a request made with a session cookie must carry an allowed Origin"
                          : "requests from origin " + printable(req.origin) + " are not allowed"};
  }
  if (want_operator && who.role != Role::operator_)
    throw HttpError{403, "forbidden",
                    "this route needs the operator role; " + who.identity + " is an observer"};
  return who;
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

void Api::finish(Call& call, ApiResponse r) noexcept {
  if (call.done.exchange(true)) return;
  try {
    if (r.content_type.starts_with("application/json") && r.file.empty())
      r.headers.emplace_back("Cache-Control", "no-store");
    // A file's status is known once it is opened, on a disk thread: the session counts it.
    if (r.file.empty()) metrics_.count_request(r.status);
    metrics_.observe_request_duration(
        call.route_class,
        std::chrono::duration<double>(std::chrono::steady_clock::now() - call.started).count());
  } catch (...) {
  }
  try {
    call.reply(std::move(r));
  } catch (const std::exception& e) {
    spdlog::error("answering a request failed: {}", printable(e.what(), 200));
  } catch (...) {
  }
}

void Api::handle(const ApiRequest& request, Reply reply,
                 const std::function<void()>& authenticated) noexcept {
  CallPtr call;
  try {
    call = std::make_shared<Call>();
    call->req = request;
    call->reply = std::move(reply);
    call->started = std::chrono::steady_clock::now();
    const std::string_view path = strip_query(call->req.target);
    const RouteMatch match = match_route(call->req.method, path);
    call->route_class = match.label;
    call->cred = identify(call->req);
    if (call->cred.who && authenticated) authenticated();
    if (auto r = route(call, path, match)) finish(*call, std::move(*r));
    return;
  } catch (const HttpError& e) {
    if (call) return finish(*call, error_response(e));
  } catch (const Error& e) {
    if (call) return finish(*call, error_response(http_status(e.kind()), e.code(), e.what()));
  } catch (const std::exception& e) {
    spdlog::error("{} {}: {}", printable(request.method, 16), printable(request.target, 80),
                  printable(e.what(), 200));
    if (call)
      return finish(*call, error_response(500, "internal", "the server failed to answer this request"));
  } catch (...) {
    if (call)
      return finish(*call, error_response(500, "internal", "the server failed to answer this request"));
  }
  // Not even the call could be made (out of memory): answer with what is left.
  try {
    if (reply) reply(error_response(503, "busy", "the server is out of resources; try again"));
  } catch (...) {
  }
}

ApiResponse Api::answer_of(const std::function<ApiResponse()>& job, const char* what) noexcept {
  try {
    try {
      return job();
    } catch (const HttpError& e) {
      return error_response(e);
    } catch (const Error& e) {
      return error_response(http_status(e.kind()), e.code(), e.what());
    } catch (const std::exception& e) {
      spdlog::error("{} failed: {}", what, printable(e.what(), 200));
      return error_response(500, "internal", std::string("the server failed to ") + what + " this request");
    }
  } catch (...) {
    return error_response(500, "internal", "the server failed to answer this request");
  }
}

void Api::offload(const CallPtr& call, std::function<ApiResponse()> job) {
  const bool queued =
      worker_.submit([this, call, job = std::move(job)] { finish(*call, answer_of(job, "plan")); });
  if (!queued)
    throw HttpError{503, "busy",
                    "the planner already has " + std::to_string(worker_.max_queued()) +
                        " requests waiting; try again in a moment"};
}

void Api::offload_disk(const CallPtr& call, std::function<ApiResponse()> job) {
  // The job may be left behind on a hung disk past the server's end (disk_pool.hpp): `this`
  // is used only in delivering, which never happens once the pool has stopped.
  const bool queued = disk_.submit([this, call, job = std::move(job)](const DiskPool::Deliver& deliver) {
    ApiResponse r = answer_of(job, "read");
    deliver([&] { finish(*call, std::move(r)); });
  });
  if (!queued)
    throw HttpError{503, "busy",
                    "the server's disk is busy (" + std::to_string(disk_.max_queued()) +
                        " reads waiting); try again in a moment"};
}

void Api::reply_when_taken(const CallPtr& call, std::function<ApiResponse()> answer) {
  controller_.when_taken([this, call, answer = std::move(answer)] {
    try {
      finish(*call, answer());
    } catch (...) {
      finish(*call, error_response(500, "internal", "the server failed to answer this request"));
    }
  });
}

Api::Answer Api::get_metrics(const CallPtr& call, std::string_view) {
  authenticate(*call, false);
  ApiResponse r;
  r.content_type = "text/plain; version=0.0.4; charset=utf-8";
  const DiskPool::Backlog disk = disk_.backlog();
  metrics_.disk_reads_waiting = disk.jobs;
  metrics_.disk_read_wait_s = disk.oldest_wait_s;
  r.body = metrics_.render(controller_.metrics());
  return r;
}

ApiResponse Api::static_file(const StaticFiles& files, const std::string& method, std::string_view path) {
  if (method != "GET") method_not_allowed("GET");
  auto f = files.resolve(path);
  if (!f) throw Error(ErrorKind::not_found, "not_found", "no such page or file");
  ApiResponse r;
  r.content_type = f->content_type;
  r.file = f->path;
  r.headers.emplace_back("Cache-Control", "no-cache");
  if (r.content_type.starts_with("text/html"))
    r.headers.emplace_back("Content-Security-Policy", path == "/fleet.html" ? kFleetCsp : kCsp);
  return r;
}

Api::Answer Api::get_health(const CallPtr&, std::string_view) {
  return json_response(200, {{"status", "ok"}});
}

Api::Answer Api::get_session(const CallPtr& call, std::string_view) {
  const Principal who = authenticate(*call, false);
  return json_response(200, {{"identity", who.identity}, {"role", to_string(who.role)}});
}

Api::Answer Api::get_robot(const CallPtr& call, std::string_view) {
  authenticate(*call, false);
  json j = wire::robot_to_json(controller_.robot());
  j["request_bounds"] = wire::to_json(controller_.bounds());
  return json_response(200, j);
}

Api::Answer Api::get_state(const CallPtr& call, std::string_view) {
  authenticate(*call, false);
  return json_response(200, state_json());
}

Api::Answer Api::post_lock(const CallPtr& call, std::string_view) {
  const Principal who = authenticate(*call, true);
  command_gate(who, false);
  const json body = body_json(call->req, true);
  std::optional<double> lease;
  if (auto it = body.find("lease_s"); it != body.end()) {
    if (!it->is_number())
      throw Error(ErrorKind::invalid, "invalid_field", "lease_s must be a number of seconds");
    lease = it->get<double>();
  }
  lock_.acquire(who.identity, lease);
  return json_response(200, lock_json());
}

Api::Answer Api::delete_lock(const CallPtr& call, std::string_view) {
  const Principal who = authenticate(*call, true);
  command_gate(who, false);
  lock_.release(who.identity);
  return json_response(200, lock_json());
}

Api::Answer Api::post_login(const CallPtr& call, std::string_view) {
  const ApiRequest& req = call->req;
  const json body = body_json(req, false);
  auto it = body.find("token");
  if (it == body.end() || !it->is_string())
    throw Error(ErrorKind::invalid, "invalid_field", "token: a string is required");
  // Checked first, limited only when invalid (see identify()).
  const auto who = auth_.check_token(it->get<std::string>());
  if (!who) {
    const bool blocked = auth_.blocked(req.remote_address);
    auth_.note_failure(req.remote_address);
    if (blocked)
      throw HttpError{429, "too_many_attempts", "too many invalid tokens from this address; wait a minute"};
    throw HttpError{401, "bad_token", "the token is not valid"};
  }
  if (!req.origin.empty() && !origin_allowed(req.origin))
    throw HttpError{403, "origin_not_allowed",
                    "logins from origin " + printable(req.origin) + " are not allowed"};
  const std::string cookie = auth_.create_session(*who);
  auto r = json_response(200, {{"identity", who->identity}, {"role", to_string(who->role)}});
  r.headers.emplace_back("Set-Cookie", std::string(Auth::kCookieName) + "=" + cookie + "; Path=/; Max-Age=" +
                                           std::to_string(static_cast<long>(config_.session_ttl_s)) +
                                           "; HttpOnly; Secure; SameSite=Strict");
  return r;
}

Api::Answer Api::post_logout(const CallPtr& call, std::string_view) {
  // A logout is a write too: a foreign page must not end the operator's session.
  if (call->cred.who && call->cred.who->via_cookie) authenticate(*call, false);
  if (auto key = auth_.drop_session_from_cookie_header(call->req.cookie)) hub_.close_session(*key);
  auto r = json_response(200, {{"status", "ok"}});
  r.headers.emplace_back("Set-Cookie", std::string(Auth::kCookieName) +
                                           "=; Path=/; Max-Age=0; HttpOnly; Secure; SameSite=Strict");
  return r;
}

std::variant<Principal, ApiResponse> Api::authorize_stream(const ApiRequest& req) noexcept {
  ApiResponse r;
  try {
    Call call;
    call.req = req;
    call.cred = identify(req);
    Principal who = authenticate(call, false);
    if (who.via_cookie && (req.origin.empty() || !origin_allowed(req.origin)))
      throw HttpError{
          403, "origin_not_allowed",
          "a cookie-authenticated stream must come from the server's own origin or an allowed one"};
    metrics_.count_request(101);
    return who;
  } catch (const HttpError& e) {
    r = error_response(e);
  } catch (const Error& e) {
    r = error_response(http_status(e.kind()), e.code(), e.what());
  } catch (...) {
    r = error_response(500, "internal", "the server failed to authorize this stream");
  }
  try {
    metrics_.count_request(r.status);
  } catch (...) {
  }
  return r;
}

}  // namespace telerobot::server
