#include "telerobot/arm/kinematics.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "telerobot/error.hpp"

namespace telerobot::arm {
namespace {

// Rounding lets a point computed exactly on the reach boundary land a hair outside it.
constexpr double kReachToleranceM = 1e-12;

// Everything inverse() needs to explain a failure; filled without allocating so that
// inverse_fast() and inverse() share one solver.
struct Solve {
  IkStatus status = IkStatus::ok;
  JointArray q{};
  double shoulder_distance_m = 0.0;  // wrist point to shoulder
  double axis_distance_m = 0.0;      // wrist point to waist axis
  double elbow_sin = 0.0;
  std::size_t joint = 0;  // offending joint when status == joint_limit
  double excess_rad = 0.0;
};

Solve solve(const RobotConfig& config, const Vec3& x) noexcept {
  Solve s;
  const double l2 = config.upper_arm_m;
  const double l3 = config.forearm_m;
  const double r = std::hypot(x.x(), x.y());
  const double z = x.z() - config.shoulder_height_m;
  const double d = std::hypot(r, z);
  s.shoulder_distance_m = d;
  s.axis_distance_m = r;
  if (d > l2 + l3 + kReachToleranceM || d < std::abs(l2 - l3) - kReachToleranceM) {
    s.status = IkStatus::unreachable;
    return s;
  }
  const double c3 = std::clamp((d * d - l2 * l2 - l3 * l3) / (2.0 * l2 * l3), -1.0, 1.0);
  const double s3 = -std::sqrt(1.0 - c3 * c3);  // the elbow-up branch
  s.elbow_sin = s3;
  s.q[0] = std::atan2(x.y(), x.x());
  s.q[1] = std::atan2(z, r) - std::atan2(l3 * s3, l2 + l3 * c3);
  s.q[2] = std::atan2(s3, c3);
  // Near the waist axis q1 is ill defined; near a straight elbow the arm loses a direction.
  if (r < Kinematics::kSingularRadiusM || std::abs(s3) < Kinematics::kMinElbowSin) {
    s.status = IkStatus::near_singular;
    return s;
  }
  for (std::size_t i = 0; i < kJoints; ++i) {
    const JointConfig& joint = config.joints[i];
    const double excess = s.q[i] < joint.min ? joint.min - s.q[i] : s.q[i] - joint.max;
    if (excess > 0.0) {
      s.status = IkStatus::joint_limit;
      s.joint = i;
      s.excess_rad = excess;
      return s;
    }
  }
  return s;
}

std::string format(const char* pattern, auto... args) {
  char buffer[320];
  std::snprintf(buffer, sizeof buffer, pattern, args...);
  return buffer;
}

std::string explain(const RobotConfig& config, const Vec3& x, const Solve& s) {
  const std::string point = format("point (%.3f, %.3f, %.3f)", x.x(), x.y(), x.z());
  const double l2 = config.upper_arm_m;
  const double l3 = config.forearm_m;
  switch (s.status) {
    case IkStatus::ok:
      return {};
    case IkStatus::unreachable:
      if (s.shoulder_distance_m > l2 + l3) {
        return point + format(" is out of reach: %.3f m from the shoulder, the arm reaches %.3f m",
                              s.shoulder_distance_m, l2 + l3);
      }
      return point +
             format(" is out of reach: %.3f m from the shoulder, the arm cannot fold closer than %.3f m",
                    s.shoulder_distance_m, std::abs(l2 - l3));
    case IkStatus::near_singular:
      if (s.axis_distance_m < Kinematics::kSingularRadiusM) {
        return point + format(" is too close to a singular pose: %.3f m from the waist axis (minimum %.3f m)",
                              s.axis_distance_m, Kinematics::kSingularRadiusM);
      }
      return point + format(
                         " is too close to a singular pose: the elbow is almost straight (|sin q3| = %.3f, "
                         "minimum %.3f)",
                         std::abs(s.elbow_sin), Kinematics::kMinElbowSin);
    case IkStatus::joint_limit: {
      const JointConfig& joint = config.joints[s.joint];
      return point + format(" needs joint '%s' at %.3f rad, %.3f rad outside its range [%.3f, %.3f]",
                            joint.name.c_str(), s.q[s.joint], s.excess_rad, joint.min, joint.max);
    }
  }
  return point + " cannot be solved";
}

}  // namespace

Kinematics::Kinematics(const RobotConfig& config) : config_(config) {}

Vec3 Kinematics::forward(const JointArray& q) const noexcept {
  const double l2 = config_.upper_arm_m;
  const double l3 = config_.forearm_m;
  const double r = l2 * std::cos(q[1]) + l3 * std::cos(q[1] + q[2]);
  const double z = config_.shoulder_height_m + l2 * std::sin(q[1]) + l3 * std::sin(q[1] + q[2]);
  return {r * std::cos(q[0]), r * std::sin(q[0]), z};
}

Mat3 Kinematics::jacobian(const JointArray& q) const noexcept {
  const double l2 = config_.upper_arm_m;
  const double l3 = config_.forearm_m;
  const double c1 = std::cos(q[0]);
  const double s1 = std::sin(q[0]);
  const double c23 = std::cos(q[1] + q[2]);
  const double s23 = std::sin(q[1] + q[2]);
  const double r = l2 * std::cos(q[1]) + l3 * c23;
  // Radial and vertical rates of the shoulder and elbow, in the plane of the arm.
  const double dr2 = -l2 * std::sin(q[1]) - l3 * s23;
  const double dr3 = -l3 * s23;
  const double dz2 = l2 * std::cos(q[1]) + l3 * c23;
  const double dz3 = l3 * c23;
  Mat3 j;
  j << -r * s1, c1 * dr2, c1 * dr3,  //
      r * c1, s1 * dr2, s1 * dr3,    //
      0.0, dz2, dz3;
  return j;
}

IkResult Kinematics::inverse(const Vec3& x) const {
  const Solve s = solve(config_, x);
  return IkResult{s.status, s.q, explain(config_, x, s)};
}

IkStatus Kinematics::inverse_fast(const Vec3& x, JointArray& q) const noexcept {
  const Solve s = solve(config_, x);
  q = s.q;
  return s.status;
}

JointArray Kinematics::inverse_or_throw(const Vec3& x, const std::string& what) const {
  IkResult result = inverse(x);
  if (result.status != IkStatus::ok) {
    throw Error(ErrorKind::unprocessable, "unreachable_waypoint", what + ": " + result.message);
  }
  return result.q;
}

bool Kinematics::within_limits(const JointArray& q) const noexcept {
  for (std::size_t i = 0; i < kJoints; ++i) {
    if (!(q[i] >= config_.joints[i].min && q[i] <= config_.joints[i].max)) return false;
  }
  return true;
}

}  // namespace telerobot::arm
