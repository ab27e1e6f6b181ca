#include "json_body.hpp"

namespace telerobot::server {

nlohmann::json parse_json(std::string_view text, int max_depth) {
  if (text.empty())
    throw Error(ErrorKind::invalid, "malformed_json", "the request body is empty; send a JSON object");
  bool too_deep = false;
  // The callback sees the depth as the parser descends; refusing there keeps a deep
  // document from being built at all.
  auto check = [&](int depth, nlohmann::json::parse_event_t event, nlohmann::json&) {
    if ((event == nlohmann::json::parse_event_t::object_start ||
         event == nlohmann::json::parse_event_t::array_start) &&
        depth >= max_depth) {
      too_deep = true;
      throw std::length_error("too deep");
    }
    return true;
  };
  try {
    return nlohmann::json::parse(text.begin(), text.end(), check);
  } catch (const std::length_error&) {
  } catch (const nlohmann::json::out_of_range&) {
    throw Error(ErrorKind::invalid, "invalid_number", "a number in the body is out of range for a double");
  } catch (const nlohmann::json::parse_error& e) {
    // nlohmann's message quotes the bytes it last read: client bytes, so only printable.
    std::string_view why = e.what();
    if (const auto p = why.find("] "); p != std::string_view::npos) why.remove_prefix(p + 2);
    throw Error(ErrorKind::invalid, "malformed_json", "the body is not valid JSON: " + printable(why, 160));
  } catch (const nlohmann::json::exception&) {
    throw Error(ErrorKind::invalid, "malformed_json", "the body is not valid JSON");
  }
  if (too_deep)
    throw Error(ErrorKind::invalid, "too_deep",
                "the JSON document nests deeper than " + std::to_string(max_depth) + " levels");
  throw Error(ErrorKind::invalid, "malformed_json", "the body is not valid JSON");
}

std::string dump(const nlohmann::json& j) noexcept {
  try {
    return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  } catch (...) {
    return "null";
  }
}

std::string error_json(const std::string& code, const std::string& message) noexcept {
  try {
    return dump(nlohmann::json{{"error", {{"code", code}, {"message", message}}}});
  } catch (...) {
    return R"({"error":{"code":"internal","message":"the server failed to describe this error"}})";
  }
}

int http_status(ErrorKind kind) noexcept {
  switch (kind) {
    case ErrorKind::invalid:
      return 400;
    case ErrorKind::unprocessable:
      return 422;
    case ErrorKind::conflict:
      return 409;
    case ErrorKind::not_found:
      return 404;
    case ErrorKind::too_many:
      return 429;
    case ErrorKind::unavailable:
      return 503;
    case ErrorKind::internal:
      break;
  }
  return 500;
}

}  // namespace telerobot::server
