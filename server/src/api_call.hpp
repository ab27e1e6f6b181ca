#pragma once
// Private to the Api's sources: one request on its way to its reply.
#include <atomic>
#include <chrono>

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

[[noreturn]] void method_not_allowed(const std::string& allow);

}  // namespace telerobot::server
