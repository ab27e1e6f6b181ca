// Planning a motion request (the paper's NRT3 and C2 on the controller's side): the approach
// from where the arm stands, the trajectory of either mode, and the checks of the whole path
// as it will be driven (reach, joint limits, duration, safety zones) before anything moves.
#include <algorithm>

#include "path_checks.hpp"
#include "telerobot/control/motion_engine.hpp"
#include "telerobot/error.hpp"
#include "telerobot/planner/planners.hpp"
#include "telerobot/planner/time_scaling.hpp"

namespace telerobot::control {

PlanResult MotionEngine::plan(const planner::MotionRequest& request, const JointArray& from) const {
  PlanResult result;
  if (request.waypoints.size() < 2) {
    throw Error(ErrorKind::invalid, "invalid_request", "a motion needs at least two waypoints");
  }
  planner::check_waypoints(kinematics_, request.waypoints);
  // An arm that stands outside the zones (pushed there, or the zones changed) may move back
  // in from where it is: its first waypoint there, and the path until it is inside.
  const Vec3 here = kinematics_.forward(from);
  const bool starts_outside = !robot_.safety.violation(here).empty();
  if (robot_.safety.enabled) {
    for (std::size_t i = 0; i < request.waypoints.size(); ++i) {
      if (i == 0 && starts_outside && (request.waypoints[0] - here).norm() < 1e-3) continue;
      if (const std::string why = robot_.safety.violation(request.waypoints[i]); !why.empty()) {
        throw Error(ErrorKind::unprocessable, "safety_zone",
                    "waypoint " + std::to_string(i + 1) + " " + point_text(request.waypoints[i]) + " is " +
                        why + "; GET /api/v1/robot lists the zones");
      }
    }
  }
  const JointArray q0 = kinematics_.inverse_or_throw(request.waypoints.front(), "waypoint 1");
  if ((kinematics_.forward(from) - request.waypoints.front()).norm() > 1e-6) {
    // At no more than the operator's speed: the approach is part of what they asked for.
    const double speed = std::min(request.velocity_m_s, options_.approach_speed_m_s);
    result.approach = planner::plan_joint_move(kinematics_, from, q0, 0.5, speed);
    if (result.approach.duration_s() > options_.bounds.max_duration_s) {
      throw Error(ErrorKind::unprocessable, "motion_too_long",
                  "the approach from where the arm is to waypoint 1 would take " +
                      std::to_string(result.approach.duration_s()) + " s at " + std::to_string(speed) +
                      " m/s; at most " + std::to_string(options_.bounds.max_duration_s) +
                      " s is allowed: raise the velocity or start closer");
    }
  }
  const planner::RequestBounds& bounds = options_.bounds;
  if (request.mode == planner::Mode::high) {
    result.motion = planner::plan_high_level(kinematics_, request, bounds.max_duration_s);
    result.path_length_m = result.motion.path_length_m;
  } else {
    const planner::Increments inc = planner::split_into_increments(request.waypoints, request.increment_m);
    result.increments = inc.per_leg;
    result.increment_points = inc.points;
    // The increments end to end without network waits: what the arm itself will do.
    planner::LivePlanner live(kinematics_, planner::request_limits(robot_, request), robot_.control_period_s);
    live.reset(q0);
    const bool stop_each = request.policy == planner::Policy::move_and_wait;
    for (std::size_t i = 0; i < inc.points.size(); ++i) {
      live.add(i + 1, inc.points[i], request.velocity_m_s, stop_each);
    }
    std::vector<planner::LiveSample> samples{{q0, request.waypoints.front()}};
    const auto max_samples = static_cast<std::size_t>(bounds.max_duration_s / robot_.control_period_s);
    while (live.commit(10000, samples) > 0) {
      planner::check_planning_stopped();
      if (samples.size() > max_samples) {
        throw Error(ErrorKind::unprocessable, "motion_too_long",
                    "the increments would take more than " + std::to_string(bounds.max_duration_s) +
                        " s; raise the velocity or the increment, or split the path");
      }
    }
    result.motion.period_s = robot_.control_period_s;
    for (const auto& s : samples) {
      result.motion.q.push_back(s.q);
      result.motion.x.push_back(s.x);
    }
    planner::finish(result.motion);
    for (std::size_t i = 0; i + 1 < request.waypoints.size(); ++i) {
      result.path_length_m += (request.waypoints[i + 1] - request.waypoints[i]).norm();
    }
    result.motion.path_length_m = result.path_length_m;
  }
  // The path as it will be driven, rounded corners and approach included.
  check_path_zones(robot_.safety, result.approach.x, true, [](const Vec3&) {
    return std::string("the approach from where the arm is to waypoint 1");
  });
  // An arm outside may still be outside where the approach ends (a short approach inside a
  // box it was stopped in): the motion may then start outside as well.
  const bool approach_ends_outside =
      result.approach.size() > 0 && !robot_.safety.allows(result.approach.x.back());
  check_path_zones(robot_.safety, result.motion.x,
                   starts_outside && (result.approach.size() == 0 || approach_ends_outside),
                   [&](const Vec3& x) {
                     const std::size_t leg = nearest_leg(request.waypoints, x);
                     return "leg " + std::to_string(leg) + " (waypoint " + std::to_string(leg) + " to " +
                            std::to_string(leg + 1) + ")";
                   });
  result.planned_duration_s = result.motion.duration_s();
  return result;
}

}  // namespace telerobot::control
