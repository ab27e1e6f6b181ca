#pragma once
// From Beast's parsed request to the Api's plain struct, and the checks an upgrade must pass
// before Beast's accept sees it. Shared by http_session and the fuzz targets.
#include <boost/beast/http/message.hpp>
#include <boost/beast/http/string_body.hpp>
#include <string>

#include "api.hpp"

namespace telerobot::server {

ApiRequest to_api_request(const boost::beast::http::request<boost::beast::http::string_body>& req,
                          const std::string& remote_address);

// What Beast's websocket accept would refuse with a plain-text 400 (method, version, key):
// refused by the caller as the contract's JSON instead.
bool valid_upgrade(const boost::beast::http::request<boost::beast::http::string_body>& req);

}  // namespace telerobot::server
