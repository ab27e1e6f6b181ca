#pragma once
// Kinematics of the 3-joint arm (waist yaw q1, shoulder pitch q2, elbow pitch q3) in the
// robot base frame (z up, metres). q2 is the upper arm's elevation above the horizontal,
// q3 the forearm's angle relative to the upper arm (negative: elbow up). The inverse is
// closed form on that one branch (q3 < 0), the branch the joint ranges allow.
#include <Eigen/Dense>
#include <string>

#include "telerobot/arm/robot_config.hpp"
#include "telerobot/core/geometry.hpp"

namespace telerobot::arm {

using telerobot::Vec3;
using Mat3 = Eigen::Matrix3d;

enum class IkStatus { ok, unreachable, joint_limit, near_singular };

struct IkResult {
  IkStatus status = IkStatus::ok;
  JointArray q{};
  std::string message;  // names the point and the reason when status != ok
};

// Sines and cosines of a pose: waist q1, shoulder q2, and q2 + q3 (the forearm's elevation).
struct PoseTrig {
  double c1 = 1.0, s1 = 0.0, c2 = 1.0, s2 = 0.0, c23 = 1.0, s23 = 0.0;
};

class Kinematics {
 public:
  explicit Kinematics(const RobotConfig& config);

  // End-effector point of joint angles q. @note real-time safe.
  Vec3 forward(const JointArray& q) const noexcept;
  // dx/dq at q. @note real-time safe.
  Mat3 jacobian(const JointArray& q) const noexcept;
  Mat3 jacobian(const PoseTrig& trig) const noexcept;
  // J'(q, qd) qd: the end-effector acceleration joint velocities qd give without any joint
  // acceleration (the second derivative of forward() along qd). @note real-time safe.
  Vec3 jacobian_rate_times(const JointArray& q, const Vec3& qd) const noexcept;
  Vec3 jacobian_rate_times(const PoseTrig& trig, const Vec3& qd) const noexcept;
  static PoseTrig trig(const JointArray& q) noexcept;
  // Closed-form inverse on the elbow-up branch; checks joint ranges and singular poses.
  IkResult inverse(const Vec3& x) const;
  // Same without building a message (for inner loops); returns status only.
  IkStatus inverse_fast(const Vec3& x, JointArray& q) const noexcept;
  // Same, and the pose's sines and cosines from the solution's geometry (no trigonometric
  // calls; equal to trig(q) to rounding) for jacobian() and jacobian_rate_times().
  IkStatus inverse_fast(const Vec3& x, JointArray& q, PoseTrig& trig) const noexcept;
  // Throws telerobot::Error(unprocessable) with the message of inverse() on failure.
  JointArray inverse_or_throw(const Vec3& x, const std::string& what) const;

  bool within_limits(const JointArray& q) const noexcept;
  const RobotConfig& config() const noexcept { return config_; }

  // Poses whose Jacobian determinant is below this (relative to L2*L3*reach) count as near
  // singular: the elbow nearly straight or the wrist point nearly on the waist axis.
  static constexpr double kSingularRadiusM = 0.02;  // distance from the waist axis
  static constexpr double kMinElbowSin = 0.1736;    // |sin q3| below this: arm almost straight

 private:
  RobotConfig config_;
};

}  // namespace telerobot::arm
