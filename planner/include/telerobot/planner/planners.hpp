#pragma once
// The two supervisory planners of the paper and the moves around them.
#include <vector>

#include "telerobot/core/increments.hpp"
#include "telerobot/planner/motion_request.hpp"
#include "telerobot/planner/path.hpp"
#include "telerobot/planner/time_scaling.hpp"
#include "telerobot/planner/trajectory.hpp"

namespace telerobot::planner {

JointLimits robot_limits(const arm::RobotConfig& config);
// The robot's limits, tightened by the request's optional joint acceleration limit.
JointLimits request_limits(const arm::RobotConfig& config, const MotionRequest& request);

// High-level supervisory control (NRT3): the whole trajectory through the waypoints, with
// rounded corners, sampled at the control period. Every sample is checked against the
// joint limits. Throws Error: invalid (fewer than two waypoints, repeated waypoints),
// unprocessable "unreachable_waypoint" / "limits_violated" naming the waypoint or leg.
// Refuses (unprocessable "motion_too_long") a motion that would take longer than
// `max_duration_s`, before any sample is made.
Trajectory plan_high_level(const arm::Kinematics& kinematics, const MotionRequest& request,
                           double max_duration_s = 1e9);

// A joint-space move from rest to rest at `fraction` of the joint limits, every joint
// arriving together (used for the approach to the first waypoint), and slow enough that the
// end effector never exceeds `max_speed_m_s` (the motion's assigned speed).
Trajectory plan_joint_move(const arm::Kinematics& kinematics, const JointArray& from, const JointArray& to,
                           double fraction = 0.5, double max_speed_m_s = 1e9);

// The paper's incremental position generator (C2), shared with the remote operator.
using core::Increments;
using core::split_into_increments;

// Checks every waypoint (reachable, inside the joint ranges, away from singularities);
// throws Error(unprocessable, "unreachable_waypoint") naming the first bad one.
void check_waypoints(const arm::Kinematics& kinematics, const std::vector<Vec3>& waypoints);

}  // namespace telerobot::planner
