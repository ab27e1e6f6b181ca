#pragma once
// One exception base for the non-real-time side. `code` is the snake_case code of the
// API's error object; `kind` says which HTTP status class the server should answer with.
#include <stdexcept>
#include <string>

namespace telerobot {

enum class ErrorKind {
  invalid,        // 400: malformed or invalid field
  unprocessable,  // 422: understood but not executable (unreachable, limits)
  conflict,       // 409: state does not allow it (motion running, estop, lock)
  not_found,      // 404
  internal,       // 500
};

class Error : public std::runtime_error {
 public:
  Error(ErrorKind kind, std::string code, const std::string& message)
      : std::runtime_error(message), kind_(kind), code_(std::move(code)) {}
  ErrorKind kind() const noexcept { return kind_; }
  const std::string& code() const noexcept { return code_; }

 private:
  ErrorKind kind_;
  std::string code_;
};

}  // namespace telerobot
