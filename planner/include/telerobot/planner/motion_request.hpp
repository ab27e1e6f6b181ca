#pragma once
// What an operator asks for (API.md "Motion requests"), already parsed from JSON.
#include <optional>
#include <string>
#include <vector>

#include "telerobot/arm/kinematics.hpp"

namespace telerobot::planner {

using arm::JointArray;
using arm::Vec3;

enum class Mode { high, low };
enum class Policy { move_and_wait, blend };

struct MotionRequest {
  Mode mode = Mode::high;
  std::vector<Vec3> waypoints;  // m, base frame
  double velocity_m_s = 0.03;   // assigned end-effector speed
  double allowance_m = 0.002;   // high mode: how far a rounded corner may leave the sharp one
  std::optional<JointArray> joint_acceleration_limit;  // may only tighten the robot's own
  double increment_m = 0.01;                           // low mode
  Policy policy = Policy::move_and_wait;               // low mode
};

// What one request may ask of the robot. Every number a client sends is checked against
// these before anything is planned, so that no request can make the planner run for long or
// allocate without bound (a motion at 1 µm/s would need days of samples).
struct RequestBounds {
  double min_velocity_m_s = 0.001;  // assigned end-effector speed
  double max_velocity_m_s = 0.5;
  double min_increment_m = 0.0005;  // low mode
  double max_increment_m = 0.1;
  double min_allowance_m = 0.0001;  // high mode corner allowance
  double max_allowance_m = 0.05;
  // A requested joint acceleration limit may tighten the robot's own down to this fraction.
  double min_acceleration_fraction = 0.05;
  std::size_t max_waypoints = 1000;
  double max_path_length_m = 50.0;  // through all waypoints
  double max_duration_s = 600.0;    // planned, approach excluded
  // Live increments the controller holds at once (taken, not yet done); more: 429 queue_full.
  // A remote operator keeps no more than this in flight.
  std::size_t max_queued_increments = 256;
};

const char* to_string(Mode mode) noexcept;
const char* to_string(Policy policy) noexcept;

}  // namespace telerobot::planner
