#pragma once
// Parsing what strangers send: JSON with a nesting-depth limit, and the contract's error form.
// Client bytes may be anything (invalid UTF-8, control characters, megabytes): nothing here
// throws on them once parsed, and error messages quote them only through printable()
// (telerobot/error.hpp).
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "telerobot/error.hpp"

namespace telerobot::server {

// Throws Error(invalid, "malformed_json" | "too_deep"). NaN and Infinity are not JSON and
// so are malformed; numbers too large for a double are "invalid_number".
nlohmann::json parse_json(std::string_view text, int max_depth);

// Serialises without ever throwing: invalid UTF-8 in strings (client bytes) is replaced by
// U+FFFD instead of making nlohmann::json throw type_error.316.
std::string dump(const nlohmann::json& j) noexcept;

// {"error": {"code", "message"}}. Never throws (a fixed body if even that fails).
std::string error_json(const std::string& code, const std::string& message) noexcept;
int http_status(ErrorKind kind) noexcept;

}  // namespace telerobot::server
