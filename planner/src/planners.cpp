#include "telerobot/planner/planners.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>
#include <string>

#include "telerobot/error.hpp"

namespace telerobot::planner {
namespace {

// The joints between grid points come from a cubic through the grid's exact inverse
// kinematics, off it by at most 2e-9 rad (TimedPath::joints_at): a sample this far outside a
// range is the path's doing, not the cubic's.
constexpr double kRangeToleranceRad = 1e-8;

// The sample where a joint leaves its range, when the extremes `report` found say one does.
std::optional<RangeExcess> outside_range(const LimitReport& report, const Trajectory& trajectory,
                                         const arm::RobotConfig& robot) {
  bool inside = !report.has_nan;
  for (std::size_t i = 0; i < 3; ++i) {
    inside &= report.q_min[i] >= robot.joints[i].min - kRangeToleranceRad &&
              report.q_max[i] <= robot.joints[i].max + kRangeToleranceRad;
  }
  if (inside) return std::nullopt;
  return first_outside_range(trajectory, robot, kRangeToleranceRad);
}

std::string leg_name(int leg) {
  return "the leg from waypoint " + std::to_string(leg + 1) + " to waypoint " + std::to_string(leg + 2);
}

}  // namespace

const char* to_string(Mode mode) noexcept {
  return mode == Mode::high ? "high" : "low";
}
const char* to_string(Policy policy) noexcept {
  return policy == Policy::blend ? "blend" : "move_and_wait";
}

JointLimits robot_limits(const arm::RobotConfig& config) {
  return {config.max_velocity(), config.max_acceleration()};
}

JointLimits request_limits(const arm::RobotConfig& config, const MotionRequest& request) {
  JointLimits limits = robot_limits(config);
  if (request.joint_acceleration_limit) {
    for (std::size_t i = 0; i < 3; ++i) {
      limits.max_acceleration[i] =
          std::min(limits.max_acceleration[i], (*request.joint_acceleration_limit)[i]);
    }
  }
  return limits;
}

void check_waypoints(const arm::Kinematics& kinematics, const std::vector<Vec3>& waypoints) {
  for (std::size_t i = 0; i < waypoints.size(); ++i) {
    const arm::IkResult ik = kinematics.inverse(waypoints[i]);
    if (ik.status != arm::IkStatus::ok) {
      throw Error(ErrorKind::unprocessable, "unreachable_waypoint",
                  "waypoint " + std::to_string(i + 1) + ": " + ik.message);
    }
  }
}

Trajectory plan_high_level(const arm::Kinematics& kinematics, const MotionRequest& request,
                           double max_duration_s) {
  if (request.waypoints.size() < 2) {
    throw Error(ErrorKind::invalid, "invalid_request", "a motion needs at least two waypoints");
  }
  for (std::size_t i = 1; i < request.waypoints.size(); ++i) {
    if ((request.waypoints[i] - request.waypoints[i - 1]).norm() < 1e-6) {
      throw Error(ErrorKind::invalid, "invalid_request",
                  "waypoints " + std::to_string(i) + " and " + std::to_string(i + 1) + " are the same point");
    }
  }
  check_waypoints(kinematics, request.waypoints);
  const JointLimits limits = request_limits(kinematics.config(), request);
  const RoundedPath rounded = make_rounded_path(request.waypoints, request.allowance_m, request.velocity_m_s);

  // Plan with a margin; should the sampled trajectory still touch a limit, plan again with a
  // wider one rather than hand the loop a trajectory it cannot follow.
  LimitReport worst;
  Vec3 where = Vec3::Zero();
  for (double safety : {0.97, 0.9, 0.8}) {
    TimeScaler scaler(kinematics, limits, safety);
    scaler.set_refuse_slow_lines(true);
    const TimedPath timed = scaler.scale(rounded.path, 0.0, leg_name);
    if (timed.duration_s() > max_duration_s) {
      std::ostringstream msg;
      msg.precision(4);
      msg << "the motion would take " << timed.duration_s() << " s; at most " << max_duration_s
          << " s is allowed: raise the velocity or split the path";
      throw Error(ErrorKind::unprocessable, "motion_too_long", msg.str());
    }
    Trajectory trajectory;
    scaler.sample(rounded.path, timed, kinematics.config().control_period_s, 0.0, trajectory);
    finish(trajectory);
    const LimitReport report = check_limits(trajectory, limits);
    // Every grid point is inside every joint's range (its inverse kinematics checks that); the
    // samples between them show a path that leaves a range and comes back in between two.
    if (const auto out = outside_range(report, trajectory, kinematics.config())) {
      const Vec3& x = trajectory.x[out->sample];
      const arm::JointConfig& joint = kinematics.config().joints[out->joint];
      std::ostringstream msg;
      msg.precision(3);
      msg << std::fixed << "the path passes (" << x.x() << ", " << x.y() << ", " << x.z()
          << "), where joint '" << joint.name << "' would be " << std::setprecision(6) << out->excess_rad
          << " rad outside its range [" << std::setprecision(3) << joint.min << ", " << joint.max
          << "]; move the waypoints away from that joint's limit";
      throw Error(ErrorKind::unprocessable, "unreachable_waypoint", msg.str());
    }
    if (report.peak_velocity_ratio <= 1.0 && report.peak_acceleration_ratio <= 1.0) {
      trajectory.path_length_m = rounded.path.length();
      trajectory.corners = rounded.corners;
      trajectory.corner_deviation_m = rounded.corner_deviation;
      return trajectory;
    }
    worst = report;
    where =
        trajectory
            .x[report.peak_acceleration_ratio > 1.0 ? report.acceleration_sample : report.velocity_sample];
  }
  std::ostringstream msg;
  msg.precision(3);
  msg << "no trajectory within the joint limits was found: near (" << where.x() << ", " << where.y() << ", "
      << where.z() << ") joint "
      << (worst.peak_acceleration_ratio > 1.0 ? worst.acceleration_joint : worst.velocity_joint) + 1
      << " would reach " << std::max(worst.peak_acceleration_ratio, worst.peak_velocity_ratio)
      << " times its limit; lower the velocity or move the waypoints away from the workspace boundary";
  throw Error(ErrorKind::unprocessable, "limits_violated", msg.str());
}

Trajectory plan_joint_move(const arm::Kinematics& kinematics, const JointArray& from, const JointArray& to,
                           double fraction, double max_speed_m_s) {
  const arm::RobotConfig& config = kinematics.config();
  const double period = config.control_period_s;
  // Trapezoid in a normalised coordinate sigma (0..1) with a third of the time accelerating:
  // peak sigma_dot = 1.5/T, peak sigma_ddot = 4.5/T^2.
  double duration = 0.0;
  for (std::size_t i = 0; i < 3; ++i) {
    const double d = std::abs(to[i] - from[i]);
    const double v = config.joints[i].max_velocity * fraction;
    const double a = config.joints[i].max_acceleration * fraction;
    duration = std::max({duration, 1.5 * d / v, std::sqrt(4.5 * d / a)});
  }
  // The tool moves at |J(q(sigma)) dq| sigma_dot: bound its largest value along the move (on
  // a fine grid of sigma, with a margin for between the grid points) by the speed asked for.
  // The grid's points and rates also give the tool's point at every sample: a cubic Hermite
  // in sigma through forward kinematics and J dq, where three sines and cosines per sample
  // were a quarter of planning the paper's path. Its error grows with the fourth power of the
  // joints' step between grid points, so the grid has a point every 1/128 rad of the largest
  // joint's travel (at most 2e-11 m off forward kinematics in test_planner, moves across whole ranges
  // included).
  const Eigen::Vector3d dq(to[0] - from[0], to[1] - from[1], to[2] - from[2]);
  const int grid = std::clamp(static_cast<int>(std::ceil(128.0 * dq.cwiseAbs().maxCoeff())), 64, 1024);
  std::vector<Vec3> knot_x(static_cast<std::size_t>(grid) + 1), knot_dx(static_cast<std::size_t>(grid) + 1);
  double tool_per_sigma = 0.0;
  for (int k = 0; k <= grid; ++k) {
    const double sigma = static_cast<double>(k) / grid;
    JointArray q{};
    for (std::size_t i = 0; i < 3; ++i) q[i] = from[i] + (to[i] - from[i]) * sigma;
    knot_x[static_cast<std::size_t>(k)] = kinematics.forward(q);
    knot_dx[static_cast<std::size_t>(k)] = kinematics.jacobian(q) * dq;
    tool_per_sigma = std::max(tool_per_sigma, knot_dx[static_cast<std::size_t>(k)].norm());
  }
  auto tool_at = [&](double sigma) {
    const double g = std::clamp(sigma, 0.0, 1.0) * grid;
    const auto j = static_cast<std::size_t>(std::min(static_cast<int>(g), grid - 1));
    const double tau = g - static_cast<double>(j), h = 1.0 / grid;
    const double tau2 = tau * tau, tau3 = tau2 * tau;
    return Vec3((2.0 * tau3 - 3.0 * tau2 + 1.0) * knot_x[j] + (tau3 - 2.0 * tau2 + tau) * h * knot_dx[j] +
                (3.0 * tau2 - 2.0 * tau3) * knot_x[j + 1] + (tau3 - tau2) * h * knot_dx[j + 1]);
  };
  if (max_speed_m_s > 0.0) duration = std::max(duration, 1.5 * 1.02 * tool_per_sigma / max_speed_m_s);
  Trajectory trajectory;
  trajectory.period_s = period;
  const auto steps = static_cast<std::size_t>(std::ceil(duration / period));
  const double T = static_cast<double>(steps) * period;
  const double ta = T / 3.0, vpeak = 1.5 / T, acc = vpeak / ta;
  trajectory.q.reserve(steps + 1);
  trajectory.x.reserve(steps + 1);
  for (std::size_t k = 0; k <= steps; ++k) {
    const double t = static_cast<double>(k) * period;
    double sigma;
    if (steps == 0) {
      sigma = 1.0;
    } else if (t < ta) {
      sigma = 0.5 * acc * t * t;
    } else if (t < T - ta) {
      sigma = 0.5 * acc * ta * ta + vpeak * (t - ta);
    } else {
      const double r = T - t;
      sigma = 1.0 - 0.5 * acc * r * r;
    }
    // Built in place, as in finish().
    trajectory.q.push_back({from[0] + (to[0] - from[0]) * sigma, from[1] + (to[1] - from[1]) * sigma,
                            from[2] + (to[2] - from[2]) * sigma});
    trajectory.x.push_back(tool_at(sigma));
  }
  finish(trajectory);
  return trajectory;
}

}  // namespace telerobot::planner
