#pragma once
// One exception base for the non-real-time side. `code` is the snake_case code of the
// API's error object; `kind` says which HTTP status class the server should answer with.
#include <stdexcept>
#include <string>
#include <string_view>

namespace telerobot {

enum class ErrorKind {
  invalid,        // 400: malformed or invalid field
  unprocessable,  // 422: understood but not executable (unreachable, limits)
  conflict,       // 409: state does not allow it (motion running, estop, lock)
  not_found,      // 404
  too_many,       // 429: a bounded queue or rate is full; try again later
  unavailable,    // 503: busy or shutting down; try again later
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

// Client bytes fit to quote in an error message or a log line: printable ASCII is kept,
// anything else (invalid UTF-8, control characters) becomes \xHH, and input beyond
// `max_chars` bytes is cut with "...". Messages never carry raw client bytes.
inline std::string printable(std::string_view bytes, std::size_t max_chars = 48) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    if (i == max_chars) {
      out += "...";
      break;
    }
    const auto c = static_cast<unsigned char>(bytes[i]);
    if (c >= 0x20 && c < 0x7f && c != '\\') {
      out += static_cast<char>(c);
    } else {
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  return out;
}

}  // namespace telerobot
