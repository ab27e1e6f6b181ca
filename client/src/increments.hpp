#pragma once
// The paper's incremental position generator (C2): each leg between waypoints is cut into
// n equal increments, n = floor(length / increment) (at least 1), so every increment is at
// least `increment` long. With the example path of API.md and 1 cm this gives 14, 17, 15.
#include <array>
#include <vector>

namespace telerobot::ctl {

using Point = std::array<double, 3>;  // m, robot base frame

struct IncrementPlan {
  std::vector<Point> targets;  // the end point of every increment, in order
  std::vector<int> per_leg;    // count per leg
};

int increments_for_leg(double length_m, double increment_m);
// Throws std::invalid_argument for fewer than 2 waypoints or increment_m <= 0.
IncrementPlan cut_into_increments(const std::vector<Point>& waypoints, double increment_m);
double distance(const Point& a, const Point& b);

}  // namespace telerobot::ctl
