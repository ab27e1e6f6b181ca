#pragma once
// Cartesian safety zones (config/robot.json "safety"): the end effector stays inside the
// workspace box and out of every keep-out box (a table, a fixture, a person's side, the
// arm's own base column). Axis-aligned boxes in the robot base frame, metres. The planner
// refuses paths that cross them, live increments that would, and the control loop brings
// the arm to a controlled stop and faults if the measured point leaves them by more than
// `margin_m`.
#include <string>
#include <vector>

#include "telerobot/core/geometry.hpp"

namespace telerobot::core {

struct ZoneBox {
  std::string name;
  Vec3 min = Vec3::Zero();
  Vec3 max = Vec3::Zero();
  // Inside the box grown by `grow` on every side (negative: shrunk).
  bool contains(const Vec3& p, double grow = 0.0) const noexcept {
    for (int i = 0; i < 3; ++i) {
      if (p[i] < min[i] - grow || p[i] > max[i] + grow) return false;
    }
    return true;
  }
};

struct SafetyZones {
  bool enabled = false;  // false: no "safety" section, nothing is checked
  ZoneBox workspace{"workspace", Vec3::Constant(-1e9), Vec3::Constant(1e9)};
  std::vector<ZoneBox> keep_out;
  double margin_m = 0.01;  // how far the measured point may stray before the loop stops the arm

  // Why `p` is not allowed ("inside keep-out zone 'table'", "outside the workspace (z above
  // 0.700 m)"), or empty when it is. `slack` > 0 tolerates that much (the loop's margin).
  std::string violation(const Vec3& p, double slack = 0.0) const;
  // violation(p, slack).empty(), without building the text (for checking whole paths).
  bool allows(const Vec3& p, double slack = 0.0) const noexcept;
};

}  // namespace telerobot::core
