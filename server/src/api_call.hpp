#pragma once
// Private to the Api's sources: one request on its way to its reply.
#include <atomic>
#include <chrono>
#include <string>
#include <string_view>

#include "api.hpp"

namespace telerobot::server {

struct Api::Call {
  ApiRequest req;  // a copy: asynchronous routes outlive the caller's request
  Api::Reply reply;
  Api::Credentials cred;
  std::chrono::steady_clock::time_point started{};
  const char* route_class = "other";
  std::atomic<bool> done{false};
};

// What the routing table says of a request's method and path (Api::match_route).
struct Api::RouteMatch {
  enum class Miss {
    none,         // `route` runs
    method,       // the path is a row's, the method is not: 405
    under_id,     // under an {id} row's prefix but no row's path: 404 "no such route"
    unknown_api,  // any other /api/ path: 404 naming it
    static_file,  // anything else: the web root
  };
  const Route* route = nullptr;
  std::string_view id;  // the path's {id} segment
  Miss miss = Miss::none;
  std::string allow;  // Miss::method: the methods the path accepts, "GET, POST"
  const char* label = "other";
};

[[noreturn]] void method_not_allowed(const std::string& allow);

}  // namespace telerobot::server
