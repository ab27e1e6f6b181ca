#pragma once
// The REST API and the stream's client messages, free of any transport: http_session and
// websocket_session translate to and from these plain structs. Thread safe.
//
// Every byte of an ApiRequest is a stranger's. handle() never throws and always replies
// exactly once: an answer or an error object, whatever the request holds. Slow work
// (planning) goes to a bounded Worker so that the calling I/O thread stays free for E-STOP.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "auth.hpp"
#include "operator_lock.hpp"
#include "server_config.hpp"
#include "static_files.hpp"
#include "telerobot/control/controller_api.hpp"

namespace telerobot::server {

class Metrics;
class StreamHub;
class StreamClient;
class LiveWatchdog;
class Worker;
class DiskPool;

struct ApiRequest {
  std::string method;  // "GET", "POST", ...
  std::string target;  // path and query
  std::string authorization, cookie, origin, sec_fetch_site;
  std::string remote_address;
  std::string body;
};

struct ApiResponse {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;
  // When set, the body is this file (read by the session on the disk's threads), up to its
  // last newline if `file_whole_rows` (a record being written, or cut short). A file that is
  // not there (or not a regular file) is answered 404 with this code and message.
  std::filesystem::path file;
  bool file_whole_rows = false;
  std::string file_missing_code;
  std::string file_missing_message;
};

class Api {
 public:
  // Called exactly once per request, from any thread (possibly before handle() returns).
  using Reply = std::function<void(ApiResponse)>;

  Api(const ServerConfig& config, control::ControllerApi& controller, Auth& auth, OperatorLock& lock,
      Metrics& metrics, StreamHub& hub, LiveWatchdog& watchdog, Worker& worker, DiskPool& disk);

  // The origins a cookie-authenticated browser may come from, once the port is known.
  void set_own_origins(std::vector<std::string> origins);
  const std::vector<std::string>& allowed_origins() const { return origins_; }

  // `authenticated` (optional) is called as soon as the request's credentials are found
  // valid, before the route runs: the connection is then no longer evictable, even while a
  // slow answer (a plan) is being computed.
  void handle(const ApiRequest& request, Reply reply,
              const std::function<void()>& authenticated = {}) noexcept;
  // Authorizes `WS /api/v1/stream`: the principal, or the error to answer instead.
  std::variant<Principal, ApiResponse> authorize_stream(const ApiRequest& request) noexcept;
  // One client→server stream message; the reply to send back (empty for none). Never throws.
  std::string handle_stream_message(const Principal& who, uint64_t stream_id, const StreamClient* client,
                                    std::string_view text) noexcept;
  // The first message on a new stream.
  std::string hello(const Principal& who, double rate_hz) const;

  nlohmann::json lock_json() const;
  nlohmann::json state_json() const;

 private:
  struct Call;  // one request on its way to its reply
  using CallPtr = std::shared_ptr<Call>;
  // What identify() found in the request's credentials, before any route looks at it.
  struct Credentials {
    std::optional<Principal> who;
    bool bad_token = false;  // a bearer token was sent and is not valid
    bool blocked = false;    // ...from an address that had too many of those already
  };

  // The routing table (api_routes.cpp): one row per (method, path) with its handler and
  // its metric label. A handler's answer, or nullopt when it replies later through `call`;
  // `id` is the path's {id} segment (empty for a path without one).
  using Answer = std::optional<ApiResponse>;
  using Handler = Answer (Api::*)(const CallPtr& call, std::string_view id);
  struct Route;
  struct RouteMatch;  // api_call.hpp
  static std::span<const Route> routes();
  static RouteMatch match_route(std::string_view method, std::string_view path);
  Answer route(const CallPtr& call, std::string_view path, const RouteMatch& match);

  // The handlers, named after their row's method and path.
  Answer get_health(const CallPtr& call, std::string_view id);
  Answer post_login(const CallPtr& call, std::string_view id);
  Answer post_logout(const CallPtr& call, std::string_view id);
  Answer get_session(const CallPtr& call, std::string_view id);
  Answer get_robot(const CallPtr& call, std::string_view id);
  Answer get_state(const CallPtr& call, std::string_view id);
  Answer post_lock(const CallPtr& call, std::string_view id);
  Answer delete_lock(const CallPtr& call, std::string_view id);
  Answer get_motions(const CallPtr& call, std::string_view id);
  Answer post_motion(const CallPtr& call, std::string_view id);
  Answer get_motion(const CallPtr& call, std::string_view id);
  Answer get_record(const CallPtr& call, std::string_view id);
  Answer post_plan(const CallPtr& call, std::string_view id);
  Answer post_increment(const CallPtr& call, std::string_view id);
  Answer post_heartbeat(const CallPtr& call, std::string_view id);
  Answer post_stop(const CallPtr& call, std::string_view id);
  Answer post_reset(const CallPtr& call, std::string_view id);
  Answer post_estop(const CallPtr& call, std::string_view id);
  Answer get_metrics(const CallPtr& call, std::string_view id);

  // The stream's table (api_stream.cpp): message type → handler, which returns the reply.
  struct StreamMessage;
  struct StreamRoute;
  using StreamHandler = std::string (Api::*)(const StreamMessage& message);
  static std::span<const StreamRoute> stream_routes();
  std::string stream_subscribe(const StreamMessage& message);
  std::string stream_increment(const StreamMessage& message);
  std::string stream_heartbeat(const StreamMessage& message);
  std::string stream_estop(const StreamMessage& message);

  control::MotionInfo existing_motion(const Call& call, std::string_view id) const;
  ApiResponse record_csv(const std::string& id, const control::MotionInfo& info);
  Credentials identify(const ApiRequest& req);
  Principal authenticate(const Call& call, bool want_operator) const;
  void command_gate(const Principal& who, bool needs_lock);
  nlohmann::json body_json(const ApiRequest& req, bool allow_empty) const;
  // Runs on the disk's threads, and may outlive the Api there: nothing of `this`.
  static ApiResponse static_file(const StaticFiles& files, const std::string& method, std::string_view path);
  bool origin_allowed(const std::string& origin) const;
  // Runs `job` on the worker; its answer (or its error) completes `call`.
  void offload(const CallPtr& call, std::function<ApiResponse()> job);
  // The same on the disk's threads (disk_pool.hpp), for what touches the file system.
  void offload_disk(const CallPtr& call, std::function<ApiResponse()> job);
  static ApiResponse answer_of(const std::function<ApiResponse()>& job, const char* what) noexcept;
  // Answers with the state once the loop has taken what was just commanded.
  void reply_when_taken(const CallPtr& call, std::function<ApiResponse()> answer);
  void finish(Call& call, ApiResponse response) noexcept;

  const ServerConfig& config_;
  control::ControllerApi& controller_;
  Auth& auth_;
  OperatorLock& lock_;
  Metrics& metrics_;
  StreamHub& hub_;
  LiveWatchdog& watchdog_;
  Worker& worker_;
  DiskPool& disk_;
  StaticFiles static_;
  RateLimiter commands_;
  RateLimiter increments_;
  std::vector<std::string> origins_;
};

// Refusals that are not one of the controller's ErrorKinds (401, 403, 405, 429 ...).
struct HttpError {
  int status;
  std::string code;
  std::string message;
  std::string allow = {};  // a 405's Allow header
};

ApiResponse json_response(int status, const nlohmann::json& body);
ApiResponse error_response(int status, const std::string& code, const std::string& message) noexcept;
ApiResponse error_response(const HttpError& e) noexcept;

}  // namespace telerobot::server
