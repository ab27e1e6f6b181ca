#pragma once
// The JSON wire format: the forms of the API's objects (API.md, proto/schemas), shared by
// telerobotd, the apps and the tests. The motion core (telerobot::control) knows nothing of
// JSON; its value types are turned into JSON here.
// Parsers validate every field and throw telerobot::Error(invalid) naming the field.
#include <nlohmann/json.hpp>

#include "telerobot/arm/robot_config.hpp"
#include "telerobot/control/motion_history.hpp"
#include "telerobot/control/types.hpp"

namespace telerobot::wire {

using nlohmann::json;

// A motion request body. Checks types, finiteness and every number against `bounds`
// (velocity, allowance, increment, acceleration limits not above the robot's own nor below
// a fraction of them, waypoint count, path length) and refuses a path that would take
// longer than bounds.max_duration_s even at the assigned speed (422 "motion_too_long").
// Reachability is the planner's job (422). Messages quote client bytes only printable().
planner::MotionRequest motion_request_from_json(const json& body, const arm::RobotConfig& robot,
                                                const planner::RequestBounds& bounds = {});
json to_json(const planner::MotionRequest& request);

// {"seq", "position", "velocity"[, "policy"]}, velocity within `bounds`.
control::Increment increment_from_json(const json& body, const planner::RequestBounds& bounds = {});

json robot_to_json(const arm::RobotConfig& robot);
json to_json(const planner::RequestBounds& bounds);
json to_json(const control::MotionSummary& summary);
json to_json(const control::MotionInfo& info);  // {"id","mode","status","message",...,"summary"?}
control::MotionInfo motion_info_from_json(const json& body);  // what to_json(MotionInfo) wrote
// {"planned_duration_s","path_length_m","samples","preview":{"t","x","q"}}; the preview
// keeps at most `max_preview_points` samples (evenly spaced, ends included).
json to_json(const control::PlanResult& plan, std::size_t max_preview_points = 500);
json to_json(const control::StateSnapshot& state);  // without "lock": the server adds it
json to_json(const control::TelemetrySample& sample);
// The same object as to_json(sample).dump() appended to `out`, written directly: the stream
// hub writes every control cycle's sample once a cycle, and building the json value cost
// several times the text. Numbers are the shortest text that reads back as the same double
// (std::to_chars), so it parses to what to_json() gives; non-finite numbers are null.
void append_json(const control::TelemetrySample& sample, std::string& out);
json to_json(const control::Event& event);  // {"type":"event","event",...}
json to_json(const control::LoopMetrics& metrics);

// to_json(MotionInfo) and motion_info_from_json() as the codec MotionHistory keeps each
// motion's summary with (telerobot::control::EngineOptions::motion_info_codec). decode()
// returns nullopt for text that is not such a summary.
control::MotionInfoCodec motion_info_codec() noexcept;

}  // namespace telerobot::wire
