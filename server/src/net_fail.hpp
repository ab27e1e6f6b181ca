#pragma once
// The one place where network errors are judged.
#include <boost/beast/core/error.hpp>

namespace telerobot::server {

// Logs a network error at debug level unless it is one of the benign ones: a peer that
// closes without TLS close_notify (stream_truncated), operations cancelled at shutdown
// (operation_aborted), a WebSocket closed by the peer (closed), plain EOF and resets.
void fail(boost::beast::error_code ec, const char* what);

}  // namespace telerobot::server
