#include "telerobot/wire/json_io.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <set>
#include <sstream>

#include "telerobot/error.hpp"

namespace telerobot::wire {

// The value types are the motion core's; this file only gives them a JSON form.
using namespace telerobot::control;

namespace {

[[noreturn]] void invalid(const std::string& message) {
  throw Error(ErrorKind::invalid, "invalid_field", message);
}

void reject_unknown(const json& body, const std::set<std::string>& known, const char* what) {
  for (const auto& [key, value] : body.items()) {
    if (!known.count(key)) invalid("unknown field '" + printable(key) + "' in " + what);
  }
}

// A number in [lo, hi]; the message names the bounds, which are what the robot can do.
double number(const json& body, const char* field, double lo, double hi, const char* unit) {
  const auto it = body.find(field);
  if (it == body.end()) invalid(std::string("field '") + field + "' is missing");
  if (!it->is_number() || !std::isfinite(it->get<double>())) {
    invalid(std::string("field '") + field + "' must be a finite number (" + unit + ")");
  }
  const double v = it->get<double>();
  if (!(v >= lo && v <= hi)) {
    std::ostringstream msg;
    msg << "field '" << field << "' must be between " << lo << " and " << hi << " " << unit << ", got " << v;
    invalid(msg.str());
  }
  return v;
}

double optional_number(const json& body, const char* field, double fallback, double lo, double hi,
                       const char* unit) {
  return body.contains(field) ? number(body, field, lo, hi, unit) : fallback;
}

Vec3 point(const json& value, const std::string& where) {
  if (!value.is_array() || value.size() != 3)
    invalid(where + " must be an array [x, y, z] of three numbers (m)");
  Vec3 p;
  for (std::size_t i = 0; i < 3; ++i) {
    if (!value[i].is_number() || !std::isfinite(value[i].get<double>())) {
      invalid(where + " must hold three finite numbers (m)");
    }
    p[static_cast<Eigen::Index>(i)] = value[i].get<double>();
  }
  return p;
}

planner::Policy policy(const json& body, planner::Policy fallback) {
  const auto it = body.find("policy");
  if (it == body.end()) return fallback;
  if (*it == "move_and_wait") return planner::Policy::move_and_wait;
  if (*it == "blend") return planner::Policy::blend;
  invalid("field 'policy' must be \"move_and_wait\" or \"blend\"");
}

json vec(const Vec3& v) {
  return json::array({v.x(), v.y(), v.z()});
}
json arr(const JointArray& a) {
  return json::array({a[0], a[1], a[2]});
}
json opt_id(const std::optional<std::string>& id) {
  return id ? json(*id) : json(nullptr);
}

json percentiles(const Percentiles& p) {
  return {{"p50", p.p50}, {"p99", p.p99}, {"p999", p.p999}, {"max", p.max}};
}

}  // namespace

planner::MotionRequest motion_request_from_json(const json& body, const arm::RobotConfig& robot,
                                                const planner::RequestBounds& bounds) {
  if (!body.is_object()) invalid("a motion request must be a JSON object");
  planner::MotionRequest r;
  const auto mode = body.find("mode");
  if (mode == body.end()) invalid("field 'mode' is missing (\"high\" or \"low\")");
  if (*mode == "high") {
    r.mode = planner::Mode::high;
    reject_unknown(body, {"mode", "waypoints", "velocity", "allowance", "joint_acceleration_limit"},
                   "a high-level request");
  } else if (*mode == "low") {
    r.mode = planner::Mode::low;
    reject_unknown(body, {"mode", "waypoints", "velocity", "increment", "policy", "joint_acceleration_limit"},
                   "a low-level request");
  } else {
    invalid("field 'mode' must be \"high\" or \"low\"");
  }
  const auto wps = body.find("waypoints");
  if (wps == body.end()) invalid("field 'waypoints' is missing");
  if (!wps->is_array() || wps->size() < 2 || wps->size() > bounds.max_waypoints) {
    invalid("field 'waypoints' must be an array of 2 to " + std::to_string(bounds.max_waypoints) +
            " points [x, y, z]");
  }
  double length = 0.0;
  for (std::size_t i = 0; i < wps->size(); ++i) {
    r.waypoints.push_back(point((*wps)[i], "waypoint " + std::to_string(i + 1)));
    if (i > 0) length += (r.waypoints[i] - r.waypoints[i - 1]).norm();
  }
  if (length > bounds.max_path_length_m) {
    std::ostringstream msg;
    msg << "the path through the waypoints is " << length << " m long; at most " << bounds.max_path_length_m
        << " m is allowed in one motion";
    invalid(msg.str());
  }
  r.velocity_m_s = number(body, "velocity", bounds.min_velocity_m_s, bounds.max_velocity_m_s, "m/s");
  if (r.mode == planner::Mode::high) {
    r.allowance_m =
        optional_number(body, "allowance", 0.002, bounds.min_allowance_m, bounds.max_allowance_m, "m");
  } else {
    r.increment_m =
        optional_number(body, "increment", 0.01, bounds.min_increment_m, bounds.max_increment_m, "m");
    r.policy = policy(body, planner::Policy::move_and_wait);
  }
  if (length / r.velocity_m_s > bounds.max_duration_s) {
    std::ostringstream msg;
    msg << "at " << r.velocity_m_s << " m/s the " << length << " m path takes at least "
        << length / r.velocity_m_s << " s; at most " << bounds.max_duration_s
        << " s is allowed: raise the velocity or split the path";
    throw Error(ErrorKind::unprocessable, "motion_too_long", msg.str());
  }
  if (const auto it = body.find("joint_acceleration_limit"); it != body.end()) {
    if (!it->is_array() || it->size() != 3)
      invalid("field 'joint_acceleration_limit' must be three numbers (rad/s^2)");
    JointArray limit{};
    for (std::size_t i = 0; i < 3; ++i) {
      const json& v = (*it)[i];
      const double robot_max = robot.joints[i].max_acceleration;
      const double robot_min = robot_max * bounds.min_acceleration_fraction;
      if (!v.is_number() || !std::isfinite(v.get<double>()) || v.get<double>() < robot_min) {
        std::ostringstream msg;
        msg << "joint_acceleration_limit[" << i << "] must be a finite number of at least " << robot_min
            << " rad/s^2 (" << bounds.min_acceleration_fraction * 100 << " % of joint '"
            << robot.joints[i].name << "' limit)";
        invalid(msg.str());
      }
      if (v.get<double>() > robot_max + 1e-12) {
        std::ostringstream msg;
        msg << "joint_acceleration_limit[" << i << "] = " << v.get<double>() << " exceeds joint '"
            << robot.joints[i].name << "' limit of " << robot_max
            << " rad/s^2; it may only tighten the robot's limits";
        invalid(msg.str());
      }
      limit[i] = v.get<double>();
    }
    r.joint_acceleration_limit = limit;
  }
  return r;
}

json to_json(const planner::MotionRequest& r) {
  json out = {{"mode", to_string(r.mode)}, {"velocity", r.velocity_m_s}};
  json wps = json::array();
  for (const Vec3& w : r.waypoints) wps.push_back(vec(w));
  out["waypoints"] = wps;
  if (r.mode == planner::Mode::high) {
    out["allowance"] = r.allowance_m;
  } else {
    out["increment"] = r.increment_m;
    out["policy"] = to_string(r.policy);
  }
  if (r.joint_acceleration_limit) out["joint_acceleration_limit"] = arr(*r.joint_acceleration_limit);
  return out;
}

Increment increment_from_json(const json& body, const planner::RequestBounds& bounds) {
  if (!body.is_object()) invalid("an increment must be a JSON object");
  reject_unknown(body, {"type", "seq", "position", "velocity", "policy"}, "an increment");
  Increment inc;
  const auto seq = body.find("seq");
  if (seq == body.end() || !seq->is_number_integer() || seq->get<int64_t>() < 0) {
    invalid("field 'seq' must be a non-negative integer");
  }
  inc.seq = seq->get<uint64_t>();
  const auto pos = body.find("position");
  if (pos == body.end()) invalid("field 'position' is missing");
  inc.position = point(*pos, "field 'position'");
  inc.velocity_m_s = number(body, "velocity", bounds.min_velocity_m_s, bounds.max_velocity_m_s, "m/s");
  inc.policy = policy(body, planner::Policy::blend);
  return inc;
}

json safety_to_json(const core::SafetyZones& zones) {
  auto box = [](const core::ZoneBox& b) {
    return json{
        {"name", b.name}, {"min", {b.min[0], b.min[1], b.min[2]}}, {"max", {b.max[0], b.max[1], b.max[2]}}};
  };
  json keep_out = json::array();
  for (const auto& b : zones.keep_out) keep_out.push_back(box(b));
  json ws = box(zones.workspace);
  ws.erase("name");
  return {{"workspace", ws}, {"keep_out", keep_out}, {"margin_m", zones.margin_m}};
}

json robot_to_json(const arm::RobotConfig& robot) {
  json joints = json::array();
  for (const auto& j : robot.joints) {
    joints.push_back({{"name", j.name},
                      {"min", j.min},
                      {"max", j.max},
                      {"max_velocity", j.max_velocity},
                      {"max_acceleration", j.max_acceleration}});
  }
  json out = {{"name", robot.name},
              {"joints", joints},
              {"control_period_s", robot.control_period_s},
              {"home", arr(robot.home)},
              {"links",
               {{"shoulder_height_m", robot.shoulder_height_m},
                {"upper_arm_m", robot.upper_arm_m},
                {"forearm_m", robot.forearm_m}}}};
  if (robot.safety.enabled) out["safety"] = safety_to_json(robot.safety);
  return out;
}

json to_json(const planner::RequestBounds& b) {
  return {{"velocity_m_s", {{"min", b.min_velocity_m_s}, {"max", b.max_velocity_m_s}}},
          {"increment_m", {{"min", b.min_increment_m}, {"max", b.max_increment_m}}},
          {"allowance_m", {{"min", b.min_allowance_m}, {"max", b.max_allowance_m}}},
          {"min_acceleration_fraction", b.min_acceleration_fraction},
          {"max_waypoints", b.max_waypoints},
          {"max_path_length_m", b.max_path_length_m},
          {"max_duration_s", b.max_duration_s},
          {"max_queued_increments", b.max_queued_increments}};
}

json to_json(const MotionSummary& s) {
  json out = {{"mode", to_string(s.mode)},
              {"status", to_string(s.status)},
              {"completion_time_s", s.completion_time_s},
              {"planned_duration_s", s.planned_duration_s},
              {"path_length_m", s.path_length_m},
              {"max_tracking_error_m", s.max_tracking_error_m},
              {"rms_tracking_error_m", s.rms_tracking_error_m},
              {"max_contour_error_m", s.max_contour_error_m},
              {"max_corner_deviation_m", s.max_corner_deviation_m},
              {"peak_speed_m_s", s.peak_speed_m_s},
              {"peak_joint_velocity_ratio", s.peak_joint_velocity_ratio},
              {"peak_joint_acceleration_ratio", s.peak_joint_acceleration_ratio},
              {"samples", s.samples},
              {"deadline_misses", s.deadline_misses},
              {"distance_m", s.distance_m},
              {"approach_duration_s", s.approach_duration_s},
              {"approach_peak_speed_m_s", s.approach_peak_speed_m_s}};
  if (s.mode == planner::Mode::low) {
    out["increments"] = s.increments;
    out["stops"] = s.stops;
    out["wait_time_s"] = s.wait_time_s;
  }
  return out;
}

json to_json(const MotionInfo& info) {
  json out = {{"id", info.id},
              {"mode", to_string(info.mode)},
              {"status", to_string(info.status)},
              {"source", info.live ? "live" : "request"},
              {"message", info.message},
              {"planned_duration_s", info.planned_duration_s},
              {"path_length_m", info.path_length_m},
              {"samples", info.samples},
              {"progress", info.progress}};
  if (info.mode == planner::Mode::low) out["policy"] = to_string(info.policy);
  if (!info.record_error.empty()) out["record_error"] = info.record_error;
  if (info.summary) out["summary"] = to_json(*info.summary);
  if (!info.path.empty()) {
    json path = json::array();
    for (const Vec3& p : info.path) path.push_back(vec(p));
    out["path"] = path;
  }
  return out;
}

MotionInfo motion_info_from_json(const json& body) {
  MotionInfo info;
  info.id = body.at("id").get<std::string>();
  info.mode = body.at("mode") == "low" ? planner::Mode::low : planner::Mode::high;
  info.policy = body.value("policy", "move_and_wait") == "blend" ? planner::Policy::blend
                                                                 : planner::Policy::move_and_wait;
  const std::string status = body.at("status").get<std::string>();
  for (MotionStatus s : {MotionStatus::queued, MotionStatus::running, MotionStatus::done,
                         MotionStatus::stopped, MotionStatus::failed}) {
    if (status == to_string(s)) info.status = s;
  }
  info.live = body.value("source", "request") == "live";
  info.message = body.value("message", "");
  info.record_error = body.value("record_error", "");
  info.planned_duration_s = body.value("planned_duration_s", 0.0);
  info.path_length_m = body.value("path_length_m", 0.0);
  info.samples = body.value("samples", uint64_t{0});
  info.progress = body.value("progress", 0.0);
  if (const auto it = body.find("summary"); it != body.end()) {
    MotionSummary s;
    const json& j = *it;
    s.mode = info.mode;
    s.status = info.status;
    s.completion_time_s = j.value("completion_time_s", 0.0);
    s.planned_duration_s = j.value("planned_duration_s", 0.0);
    s.path_length_m = j.value("path_length_m", 0.0);
    s.max_tracking_error_m = j.value("max_tracking_error_m", 0.0);
    s.rms_tracking_error_m = j.value("rms_tracking_error_m", 0.0);
    s.max_contour_error_m = j.value("max_contour_error_m", 0.0);
    s.max_corner_deviation_m = j.value("max_corner_deviation_m", 0.0);
    s.peak_speed_m_s = j.value("peak_speed_m_s", 0.0);
    s.peak_joint_velocity_ratio = j.value("peak_joint_velocity_ratio", 0.0);
    s.peak_joint_acceleration_ratio = j.value("peak_joint_acceleration_ratio", 0.0);
    s.samples = j.value("samples", uint64_t{0});
    s.deadline_misses = j.value("deadline_misses", uint64_t{0});
    s.increments = j.value("increments", std::vector<int>{});
    s.stops = j.value("stops", 0);
    s.wait_time_s = j.value("wait_time_s", 0.0);
    s.distance_m = j.value("distance_m", 0.0);
    s.approach_duration_s = j.value("approach_duration_s", 0.0);
    s.approach_peak_speed_m_s = j.value("approach_peak_speed_m_s", 0.0);
    info.summary = s;
  }
  return info;
}

namespace {
// At most `max_points` evenly spaced samples of `t` (ends included); times start at `t0_s`.
json preview_of(const planner::Trajectory& t, std::size_t max_points, double t0_s) {
  json ts = json::array(), xs = json::array(), qs = json::array();
  const std::size_t n = t.size();
  const std::size_t points = std::min(n, std::max<std::size_t>(2, max_points));
  for (std::size_t j = 0; j < points && n > 0; ++j) {
    const std::size_t k = points == 1 ? 0 : j * (n - 1) / (points - 1);
    ts.push_back(t0_s + static_cast<double>(k) * t.period_s);
    xs.push_back(vec(t.x[k]));
    qs.push_back(arr(t.q[k]));
  }
  return {{"t", ts}, {"x", xs}, {"q", qs}};
}

double peak_speed(const planner::Trajectory& t) {
  double peak = 0.0;
  for (std::size_t k = 1; k < t.size(); ++k) peak = std::max(peak, (t.x[k] - t.x[k - 1]).norm() / t.period_s);
  return peak;
}
}  // namespace

json to_json(const PlanResult& plan, std::size_t max_preview_points) {
  const planner::Trajectory& t = plan.motion;
  json preview = preview_of(t, max_preview_points, 0.0);
  // The approach comes first, at negative times so that the motion proper starts at 0.
  if (plan.approach.size() > 0)
    preview["approach"] = preview_of(plan.approach, max_preview_points / 4, -plan.approach.duration_s());
  json out = {{"planned_duration_s", plan.planned_duration_s},
              {"path_length_m", plan.path_length_m},
              {"samples", t.size()},
              {"approach_duration_s", plan.approach.duration_s()},
              {"approach_peak_speed_m_s", peak_speed(plan.approach)},
              {"preview", preview}};
  if (!plan.increments.empty()) out["increments"] = plan.increments;
  return out;
}

json to_json(const StateSnapshot& s) {
  return {{"controller", to_string(s.controller)},
          {"q", arr(s.q)},
          {"x", vec(s.x)},
          {"motion_id", opt_id(s.motion_id)},
          {"cycle", s.cycle},
          {"increments",
           {{"last_seq", s.last_increment_seq},
            {"done_seq", s.done_increment_seq},
            {"queued", s.queued_increments}}}};
}

json to_json(const TelemetrySample& s) {
  return {{"cycle", s.cycle},
          {"t", s.t_s},
          {"q", arr(s.q)},
          {"q_ref", arr(s.q_ref)},
          {"x", vec(s.x)},
          {"x_ref", vec(s.x_ref)},
          {"controller", to_string(s.controller)}};
}

namespace {
void append_number(double v, std::string& out) {
  if (!std::isfinite(v)) {
    out += "null";
    return;
  }
  char buf[32];
  char* end = std::to_chars(buf, buf + sizeof buf, v).ptr;
  out.append(buf, end);
  // A number with a fraction or an exponent, as nlohmann writes a double: "2.0", "-0.0" (the
  // sign kept), not the integers "2" and "-0".
  if (std::find_if(buf, end, [](char c) { return c == '.' || c == 'e'; }) == end) out += ".0";
}
template <typename V>
void append_triple(const V& v, std::string& out) {
  out += '[';
  append_number(v[0], out);
  out += ',';
  append_number(v[1], out);
  out += ',';
  append_number(v[2], out);
  out += ']';
}
}  // namespace

void append_json(const TelemetrySample& s, std::string& out) {
  // The keys in to_json()'s (sorted) order.
  out += R"({"controller":")";
  out += to_string(s.controller);
  out += R"(","cycle":)";
  char buf[24];
  out.append(buf, std::to_chars(buf, buf + sizeof buf, s.cycle).ptr);
  out += R"(,"q":)";
  append_triple(s.q, out);
  out += R"(,"q_ref":)";
  append_triple(s.q_ref, out);
  out += R"(,"t":)";
  append_number(s.t_s, out);
  out += R"(,"x":)";
  append_triple(s.x, out);
  out += R"(,"x_ref":)";
  append_triple(s.x_ref, out);
  out += '}';
}

json to_json(const Event& e) {
  json out = {
      {"type", "event"}, {"event", e.event}, {"motion_id", opt_id(e.motion_id)}, {"message", e.message}};
  if (e.seq) out["seq"] = *e.seq;
  if (e.progress) out["progress"] = *e.progress;
  return out;
}

json to_json(const LoopMetrics& m) {
  return {{"period_s", m.period_s},
          {"cycles", m.cycles},
          {"deadline_misses", m.deadline_misses},
          {"skipped_periods", m.skipped_periods},
          {"underruns", m.underruns},
          {"late_sample_stops", m.late_sample_stops},
          {"plant_warnings", m.plant_warnings},
          {"plant_errors", m.plant_errors},
          {"realtime", m.realtime_scheduling},
          {"wake_latency_us", percentiles(m.wake_latency_us)},
          {"compute_us", percentiles(m.compute_us)}};
}

control::MotionInfoCodec motion_info_codec() noexcept {
  constexpr auto encode = [](const MotionInfo& info) { return to_json(info).dump(); };
  constexpr auto decode = [](const std::string& text) -> std::optional<MotionInfo> {
    try {
      return motion_info_from_json(json::parse(text));
    } catch (const std::exception&) {  // not JSON, or not a summary
      return std::nullopt;
    }
  };
  return {+encode, +decode};
}

}  // namespace telerobot::wire
