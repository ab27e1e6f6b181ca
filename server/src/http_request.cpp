#include "http_request.hpp"

#include <cctype>

namespace telerobot::server {

namespace http = boost::beast::http;

ApiRequest to_api_request(const http::request<http::string_body>& req, const std::string& remote_address) {
  ApiRequest a;
  a.method = std::string(req.method_string());
  a.target = std::string(req.target());
  a.authorization = std::string(req[http::field::authorization]);
  a.cookie = std::string(req[http::field::cookie]);
  a.origin = std::string(req[http::field::origin]);
  a.sec_fetch_site = std::string(req["Sec-Fetch-Site"]);
  a.remote_address = remote_address;
  a.body = req.body();
  return a;
}

bool valid_upgrade(const http::request<http::string_body>& req) {
  const std::string_view key = req[http::field::sec_websocket_key];
  if (req.method() != http::verb::get || req.version() != 11 ||
      req[http::field::sec_websocket_version] != "13")
    return false;
  if (key.size() != 24 || !key.ends_with("==")) return false;  // base64 of 16 bytes
  for (char c : key.substr(0, 22))
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '+' || c == '/')) return false;
  return true;
}

}  // namespace telerobot::server
