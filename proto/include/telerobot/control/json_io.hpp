#pragma once
// Transitional: the wire format moved to telerobot/wire/json_io.hpp (namespace
// telerobot::wire). server/src/stream_hub.cpp, which is being reworked on another branch,
// still includes this path and calls control::to_json; these names keep it building until it
// includes the wire header itself. Then delete this file. It lives in the wire library
// (proto/), so the motion core still knows nothing of JSON. New code: do not include it.
#include "telerobot/wire/json_io.hpp"

namespace telerobot::control {

using wire::increment_from_json;
using wire::motion_info_from_json;
using wire::motion_request_from_json;
using wire::robot_to_json;
using wire::to_json;

}  // namespace telerobot::control
