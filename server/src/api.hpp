#pragma once
// The REST API and the stream's client messages, free of any transport: http_session and
// websocket_session translate to and from these plain structs. Thread safe.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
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

struct ApiRequest {
  std::string method;  // "GET", "POST", ...
  std::string target;  // path and query
  std::string authorization, cookie, origin;
  std::string remote_address;
  std::string body;
};

struct ApiResponse {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;
  std::filesystem::path file;  // when set, the body is this file
};

class Api {
 public:
  Api(const ServerConfig& config, control::ControllerApi& controller, Auth& auth, OperatorLock& lock,
      Metrics& metrics, StreamHub& hub, LiveWatchdog& watchdog);

  // The origins a cookie-authenticated browser may come from, once the port is known.
  void set_own_origins(std::vector<std::string> origins);
  const std::vector<std::string>& allowed_origins() const { return origins_; }

  ApiResponse handle(const ApiRequest& request);
  // Authorizes `WS /api/v1/stream`: the principal, or the error to answer instead.
  std::variant<Principal, ApiResponse> authorize_stream(const ApiRequest& request);
  // One client→server stream message; the reply to send back (empty for none).
  std::string handle_stream_message(const Principal& who, uint64_t stream_id, const StreamClient* client,
                                    std::string_view text);
  // The first message on a new stream.
  std::string hello(const Principal& who, double rate_hz) const;

  nlohmann::json lock_json() const;
  nlohmann::json state_json() const;

 private:
  ApiResponse route(const ApiRequest& req, std::string_view path);
  ApiResponse route_api(const ApiRequest& req, std::string_view path);
  Principal authenticate(const ApiRequest& req, bool want_operator);
  void command_gate(const Principal& who, bool needs_lock);
  nlohmann::json body_json(const ApiRequest& req, bool allow_empty) const;
  ApiResponse login(const ApiRequest& req);
  ApiResponse motions_route(const ApiRequest& req, std::string_view rest);
  ApiResponse static_file(const ApiRequest& req, std::string_view path);
  bool origin_allowed(const std::string& origin) const;

  const ServerConfig& config_;
  control::ControllerApi& controller_;
  Auth& auth_;
  OperatorLock& lock_;
  Metrics& metrics_;
  StreamHub& hub_;
  LiveWatchdog& watchdog_;
  StaticFiles static_;
  RateLimiter commands_;
  RateLimiter increments_;
  std::vector<std::string> origins_;
};

}  // namespace telerobot::server
