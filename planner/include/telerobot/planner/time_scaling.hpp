#pragma once
// Time-optimal speed along a path under joint velocity and acceleration limits and the
// assigned end-effector speed (the paper's planner [8] in spirit): on a fine grid of arc
// length, the joint accelerations q'(s) s_ddot + q''(s) s_dot^2 stay within their limits,
// so straight lines accelerate at the highest rate the most loaded joint allows, and each
// corner is passed at the highest tangential speed its curvature allows.
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "telerobot/planner/path.hpp"
#include "telerobot/planner/trajectory.hpp"

namespace telerobot::planner {

// Shutdown: every plan being computed, in any thread, ends soon with
// Error(unavailable, "shutting_down") instead of running to its end. Process-wide, one way.
void stop_planning() noexcept;
// Throws that error once stop_planning() was called; the planner's long loops call it.
void check_planning_stopped();

struct JointLimits {
  JointArray max_velocity{};      // rad/s
  JointArray max_acceleration{};  // rad/s^2
};

// Speed profile over the grid; s_dot^2 is piecewise linear in s between grid points
// (constant path acceleration on each interval).
class TimedPath {
 public:
  double duration_s() const noexcept { return t_.empty() ? 0.0 : t_.back(); }
  double length() const noexcept { return s_.empty() ? 0.0 : s_.back(); }
  // Arc length and speed at time t (clamped to the ends); `hint` speeds up forward scans.
  void state_at(double t, double& s, double& s_dot, std::size_t& hint) const noexcept;
  // Joint angles at arc length s: a cubic Hermite between the grid points around s, through
  // their inverse kinematics and its derivative q'(s). Off the exact inverse kinematics of
  // the path point by the fourth power of the grid step times q''''(s) / 384 (at most 2e-9
  // rad, 5e-10 m at the tool, over test_planner's 150 random paths), and nine multiplications
  // instead of four arc tangents. `hint` speeds up forward scans.
  void joints_at(double s, std::size_t& hint, JointArray& q) const noexcept;
  // First time the path reaches arc length s.
  double time_at(double s) const noexcept;
  double peak_speed() const noexcept;

 private:
  friend class TimeScaler;
  std::vector<double> s_, x_, t_;  // x = s_dot^2
  // On every interval: the speed at its start and its constant path acceleration.
  std::vector<double> v_, u_;
  // On every grid interval k, the joints' cubic in tau = (s - s_[k]) / its length:
  // q = c[0] + tau (c[1] + tau (c[2] + tau c[3])); and 1 / its length.
  struct JointCubic {
    Vec3 c[4];
  };
  std::vector<JointCubic> joints_;
  std::vector<double> per_length_;
};

class TimeScaler {
 public:
  // Limits are planned at `safety` times their value so that the sampled trajectory keeps
  // a margin against the real limits.
  TimeScaler(const arm::Kinematics& kinematics, const JointLimits& limits, double safety = 0.97);

  // When set, a straight line whose assigned speed would need a joint above its velocity
  // limit is refused (Error "limits_violated") instead of being slowed down.
  void set_refuse_slow_lines(bool refuse) noexcept { refuse_slow_lines_ = refuse; }

  // Names a leg in error messages ("the leg from waypoint 2 to waypoint 3").
  using LegNamer = std::function<std::string(int leg)>;

  // Starts at `start_speed` (m/s) and ends at rest. Throws Error(unprocessable,
  // "unreachable_waypoint") when the path leaves the workspace or comes near a singularity.
  TimedPath scale(const Path& path, double start_speed, const LegNamer& name_leg,
                  double max_grid_step_m = 1e-3) const;

  // Samples the timed path every `period_s` from `t0` (inclusive) while t <= duration,
  // always ending with the final point. Appends to `out` (q, x; qd filled by finish()).
  void sample(const Path& path, const TimedPath& timed, double period_s, double t0, Trajectory& out) const;

 private:
  const arm::Kinematics& kinematics_;
  JointLimits limits_;
  double safety_;
  bool refuse_slow_lines_ = false;
};

// Fills qd = (q[k+1]-q[k])/period (zero at the end).
void finish(Trajectory& trajectory);

struct LimitReport {
  double peak_velocity_ratio = 0.0;
  double peak_acceleration_ratio = 0.0;
  int velocity_joint = -1;  // worst joint
  int acceleration_joint = -1;
  std::size_t velocity_sample = 0;
  std::size_t acceleration_sample = 0;
  JointArray q_min{}, q_max{};  // each joint's extremes over the samples (NaN aside)
  bool has_nan = false;
};
// Peak |qd|/limit and |qdd|/limit over the samples (finite differences at the period).
LimitReport check_limits(const Trajectory& trajectory, const JointLimits& limits);

struct RangeExcess {
  std::size_t sample = 0;
  std::size_t joint = 0;
  double excess_rad = 0.0;  // beyond the range
};
// The first sample with a joint more than `tolerance_rad` outside its range (or NaN), if any.
std::optional<RangeExcess> first_outside_range(const Trajectory& trajectory, const arm::RobotConfig& robot,
                                               double tolerance_rad);

}  // namespace telerobot::planner
