#include "telerobot/core/increments.hpp"

#include <algorithm>
#include <cmath>

namespace telerobot::core {

Increments split_into_increments(const std::vector<Vec3>& waypoints, double increment_m) {
  Increments out;
  for (std::size_t leg = 0; leg + 1 < waypoints.size(); ++leg) {
    const Vec3 d = waypoints[leg + 1] - waypoints[leg];
    const int n = std::max(1, static_cast<int>(std::floor(d.norm() / increment_m + 1e-9)));
    for (int k = 1; k <= n; ++k) out.points.push_back(waypoints[leg] + d * (static_cast<double>(k) / n));
    out.per_leg.push_back(n);
  }
  return out;
}

}  // namespace telerobot::core
