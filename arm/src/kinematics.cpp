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
  PoseTrig trig;
};

Solve solve(const RobotConfig& config, const Vec3& x) noexcept {
  Solve s;
  const double l2 = config.upper_arm_m;
  const double l3 = config.forearm_m;
  // sqrt of the sum of squares, not std::hypot: these are lengths of a metre or so, which
  // cannot overflow, and hypot's care for that was an eighth of planning the paper's path.
  const double r = std::sqrt(x.x() * x.x() + x.y() * x.y());
  const double z = x.z() - config.shoulder_height_m;
  const double d = std::sqrt(r * r + z * z);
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
  // The same angles' sines and cosines from the triangle: q1 from the wrist point's
  // direction, q2 = alpha - beta with alpha the wrist point's elevation and beta the
  // shoulder-to-wrist line's angle to the upper arm.
  if (r > 0.0 && d > 0.0) {
    const double bx = l2 + l3 * c3, by = l3 * s3, b = std::sqrt(bx * bx + by * by);
    const double ca = r / d, sa = z / d, cb = bx / b, sb = by / b;
    PoseTrig& t = s.trig;
    t.c1 = x.x() / r;
    t.s1 = x.y() / r;
    t.c2 = ca * cb + sa * sb;
    t.s2 = sa * cb - ca * sb;
    t.c23 = t.c2 * c3 - t.s2 * s3;
    t.s23 = t.s2 * c3 + t.c2 * s3;
  }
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

PoseTrig Kinematics::trig(const JointArray& q) noexcept {
  return {std::cos(q[0]), std::sin(q[0]),        std::cos(q[1]),
          std::sin(q[1]), std::cos(q[1] + q[2]), std::sin(q[1] + q[2])};
}

Mat3 Kinematics::jacobian(const JointArray& q) const noexcept {
  return jacobian(trig(q));
}

Mat3 Kinematics::jacobian(const PoseTrig& t) const noexcept {
  const double l2 = config_.upper_arm_m;
  const double l3 = config_.forearm_m;
  const double r = l2 * t.c2 + l3 * t.c23;
  // Radial and vertical rates of the shoulder and elbow, in the plane of the arm.
  const double dr2 = -l2 * t.s2 - l3 * t.s23;
  const double dr3 = -l3 * t.s23;
  const double dz2 = l2 * t.c2 + l3 * t.c23;
  const double dz3 = l3 * t.c23;
  Mat3 j;
  j << -r * t.s1, t.c1 * dr2, t.c1 * dr3,  //
      r * t.c1, t.s1 * dr2, t.s1 * dr3,    //
      0.0, dz2, dz3;
  return j;
}

Vec3 Kinematics::jacobian_rate_times(const JointArray& q, const Vec3& qd) const noexcept {
  return jacobian_rate_times(trig(q), qd);
}

Vec3 Kinematics::jacobian_rate_times(const PoseTrig& t, const Vec3& qd) const noexcept {
  const double l2 = config_.upper_arm_m;
  const double l3 = config_.forearm_m;
  const double u1 = qd[0], u2 = qd[1], w = qd[1] + qd[2];
  // forward() is (r c1, r s1, z) with r = l2 c2 + l3 c23 and z = h + l2 s2 + l3 s23.
  const double r = l2 * t.c2 + l3 * t.c23;
  const double dr = -(l2 * t.s2 * u2 + l3 * t.s23 * w);
  const double ddr = -(l2 * t.c2 * u2 * u2 + l3 * t.c23 * w * w);
  const double ddz = -(l2 * t.s2 * u2 * u2 + l3 * t.s23 * w * w);
  return {ddr * t.c1 - 2.0 * dr * t.s1 * u1 - r * t.c1 * u1 * u1,
          ddr * t.s1 + 2.0 * dr * t.c1 * u1 - r * t.s1 * u1 * u1, ddz};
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

IkStatus Kinematics::inverse_fast(const Vec3& x, JointArray& q, PoseTrig& trig) const noexcept {
  const Solve s = solve(config_, x);
  q = s.q;
  trig = s.trig;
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
