#pragma once
// Parsing what strangers send: JSON with a nesting-depth limit, and the contract's error form.
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "telerobot/error.hpp"

namespace telerobot::server {

// Throws Error(invalid, "malformed_json" | "too_deep"). NaN and Infinity are not JSON and
// so are malformed; numbers too large for a double are "invalid_number".
nlohmann::json parse_json(std::string_view text, int max_depth);

// {"error": {"code", "message"}}
std::string error_json(const std::string& code, const std::string& message);
int http_status(ErrorKind kind) noexcept;

}  // namespace telerobot::server
