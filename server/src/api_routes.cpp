// The routing table: (method, path) → handler and the route's metric label, in one place so
// that the router and the request-duration histogram cannot disagree.
#include <cctype>
#include <string>

#include "api.hpp"
#include "api_call.hpp"
#include "telerobot/error.hpp"

namespace telerobot::server {

// One row. `pattern` is an exact path, or a path with one "{id}" segment that stands for a
// motion id (1 to 64 of [A-Za-z0-9_-]) and may be followed by a fixed suffix.
struct Api::Route {
  std::string_view method;
  std::string_view pattern;
  Handler handler;
  const char* label;  // a small fixed set, never the raw path: made-up URLs cannot grow /metrics
};

namespace {

constexpr std::string_view kIdSegment = "{id}";

bool valid_id(std::string_view id) {
  if (id.empty() || id.size() > 64) return false;
  for (char c : id)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_')) return false;
  return true;
}

// A pattern's fixed parts around its {id}; no id: the whole pattern is the prefix.
struct PatternParts {
  std::string_view prefix, suffix;
  bool has_id;
};

PatternParts parts(std::string_view pattern) {
  const auto at = pattern.find(kIdSegment);
  if (at == std::string_view::npos) return {pattern, {}, false};
  return {pattern.substr(0, at), pattern.substr(at + kIdSegment.size()), true};
}

// Whether `path` matches `pattern`; its {id} segment goes to `id`.
bool matches(std::string_view pattern, std::string_view path, std::string_view& id) {
  const PatternParts p = parts(pattern);
  if (!p.has_id) return path == pattern;
  if (path.size() < p.prefix.size() + p.suffix.size() || !path.starts_with(p.prefix) ||
      !path.ends_with(p.suffix))
    return false;
  const auto candidate = path.substr(p.prefix.size(), path.size() - p.prefix.size() - p.suffix.size());
  if (!valid_id(candidate)) return false;
  id = candidate;
  return true;
}

}  // namespace

std::span<const Api::Route> Api::routes() {
  // Rows of one path are listed together; their order is the order of a 405's method list.
  static const Route kRoutes[] = {
      {"GET", "/api/v1/health", &Api::get_health, "health"},
      {"POST", "/api/v1/login", &Api::post_login, "session"},
      {"POST", "/api/v1/logout", &Api::post_logout, "session"},
      {"GET", "/api/v1/session", &Api::get_session, "session"},
      {"GET", "/api/v1/robot", &Api::get_robot, "state"},
      {"GET", "/api/v1/state", &Api::get_state, "state"},
      {"POST", "/api/v1/lock", &Api::post_lock, "lock"},
      {"DELETE", "/api/v1/lock", &Api::delete_lock, "lock"},
      {"GET", "/api/v1/motions", &Api::get_motions, "motions"},
      {"POST", "/api/v1/motions", &Api::post_motion, "motions"},
      {"GET", "/api/v1/motions/{id}", &Api::get_motion, "motion"},
      {"GET", "/api/v1/motions/{id}/record.csv", &Api::get_record, "record"},
      {"POST", "/api/v1/plans", &Api::post_plan, "plans"},
      {"POST", "/api/v1/increments", &Api::post_increment, "increments"},
      {"POST", "/api/v1/heartbeat", &Api::post_heartbeat, "increments"},
      {"POST", "/api/v1/stop", &Api::post_stop, "stop"},
      {"POST", "/api/v1/reset", &Api::post_reset, "stop"},
      {"POST", "/api/v1/estop", &Api::post_estop, "stop"},
      {"GET", "/metrics", &Api::get_metrics, "metrics"},
  };
  return kRoutes;
}

Api::RouteMatch Api::match_route(std::string_view method, std::string_view path) {
  RouteMatch m;
  for (const Route& row : routes()) {
    std::string_view id;
    if (!matches(row.pattern, path, id)) continue;
    m.label = row.label;
    if (row.method == method) {
      m.route = &row;
      m.id = id;
      return m;
    }
    m.allow += m.allow.empty() ? "" : ", ";
    m.allow += row.method;
  }
  if (!m.allow.empty()) {
    m.miss = RouteMatch::Miss::method;
    return m;
  }
  // Under an {id} pattern's prefix but no row's path (a malformed id, a tail no row has):
  // labelled like the row whose suffix it ends with, else like the one without a suffix.
  for (const Route& row : routes()) {
    const PatternParts p = parts(row.pattern);
    if (!p.has_id || !path.starts_with(p.prefix)) continue;
    m.miss = RouteMatch::Miss::under_id;
    if (!p.suffix.empty() && path.ends_with(p.suffix)) {
      m.label = row.label;
      break;
    }
    if (p.suffix.empty()) m.label = row.label;
  }
  if (m.miss == RouteMatch::Miss::under_id) return m;
  if (path.starts_with("/api/")) {
    m.miss = RouteMatch::Miss::unknown_api;
    m.label = "other";
  } else {
    m.miss = RouteMatch::Miss::static_file;
    m.label = "static";
  }
  return m;
}

std::optional<ApiResponse> Api::route(const CallPtr& call, std::string_view path, const RouteMatch& match) {
  if (match.route) return (this->*match.route->handler)(call, match.id);
  switch (match.miss) {
    case RouteMatch::Miss::method:
      method_not_allowed(match.allow);
    case RouteMatch::Miss::under_id:
      throw Error(ErrorKind::not_found, "not_found", "no such route");
    case RouteMatch::Miss::unknown_api:
      throw Error(ErrorKind::not_found, "not_found", "no such route: " + printable(path, 80));
    case RouteMatch::Miss::none:
    case RouteMatch::Miss::static_file:
      break;
  }
  // Finding the file (it follows links) touches the disk: on the disk's threads.
  offload_disk(call, [files = static_, method = call->req.method, path = std::string(path)] {
    return static_file(files, method, path);
  });
  return std::nullopt;
}

}  // namespace telerobot::server
