#pragma once
// The paper's incremental position generator (C2): each leg is cut into
// n = floor(length / increment) equal increments (at least one), which reproduces the
// paper's 14, 17 and 15 increments of 1 cm for its 0.476 m path. The planner and the
// remote operator use this one rule, so the counts streamed are the counts planned.
#include <vector>

#include "telerobot/core/geometry.hpp"

namespace telerobot::core {

struct Increments {
  std::vector<Vec3> points;  // the end of every increment, in order
  std::vector<int> per_leg;  // count per leg
};
Increments split_into_increments(const std::vector<Vec3>& waypoints, double increment_m);

}  // namespace telerobot::core
