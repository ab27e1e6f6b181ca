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

const char* to_string(Mode mode) noexcept;
const char* to_string(Policy policy) noexcept;

}  // namespace telerobot::planner
