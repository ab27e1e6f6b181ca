#include "increments.hpp"

#include <cmath>
#include <stdexcept>

namespace telerobot::ctl {

double distance(const Point& a, const Point& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                   (a[2] - b[2]) * (a[2] - b[2]));
}

int increments_for_leg(double length_m, double increment_m) {
  // The small tolerance keeps a leg of exactly k increments (up to rounding) at k.
  const double n = std::floor(length_m / increment_m + 1e-9);
  return n < 1.0 ? 1 : static_cast<int>(n);
}

IncrementPlan cut_into_increments(const std::vector<Point>& waypoints, double increment_m) {
  if (waypoints.size() < 2) throw std::invalid_argument("a path needs at least 2 waypoints");
  if (!(increment_m > 0.0) || !std::isfinite(increment_m))
    throw std::invalid_argument("increment must be > 0");
  IncrementPlan plan;
  for (std::size_t i = 0; i + 1 < waypoints.size(); ++i) {
    const Point& a = waypoints[i];
    const Point& b = waypoints[i + 1];
    const int n = increments_for_leg(distance(a, b), increment_m);
    plan.per_leg.push_back(n);
    for (int k = 1; k <= n; ++k) {
      const double s = static_cast<double>(k) / n;
      plan.targets.push_back({a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]), a[2] + s * (b[2] - a[2])});
    }
  }
  return plan;
}

}  // namespace telerobot::ctl
