#include "path_checks.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "telerobot/error.hpp"

namespace telerobot::control {

std::string point_text(const Vec3& p) {
  char text[80];
  std::snprintf(text, sizeof text, "(%.3f, %.3f, %.3f)", p[0], p[1], p[2]);
  return text;
}

std::size_t nearest_leg(const std::vector<Vec3>& waypoints, const Vec3& p) {
  std::size_t best = 1;
  double best_d = 1e300;
  for (std::size_t i = 0; i + 1 < waypoints.size(); ++i) {
    const Vec3 a = waypoints[i], d = waypoints[i + 1] - a;
    const double t = d.squaredNorm() > 0 ? std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0, 1.0) : 0.0;
    const double dist = (a + d * t - p).norm();
    if (dist < best_d) {
      best_d = dist;
      best = i + 1;
    }
  }
  return best;
}

void check_path_zones(const core::SafetyZones& zones, const std::vector<Vec3>& xs, bool may_start_outside,
                      const std::function<std::string(const Vec3&)>& where) {
  if (!zones.enabled) return;
  bool inside = !may_start_outside;
  for (const Vec3& x : xs) {
    if (zones.allows(x)) {
      inside = true;
    } else if (inside) {
      throw Error(ErrorKind::unprocessable, "safety_zone",
                  where(x) + " passes " + point_text(x) + ", " + zones.violation(x) +
                      "; move the waypoints (GET /api/v1/robot lists the zones)");
    }
  }
}

void check_increment_zones(const core::SafetyZones& zones, const Vec3& from, const Increment& increment) {
  if (!zones.enabled) return;
  if (const std::string why = zones.violation(increment.position); !why.empty()) {
    throw Error(ErrorKind::unprocessable, "safety_zone",
                "increment " + std::to_string(increment.seq) + ": its target " +
                    point_text(increment.position) + " is " + why);
  }
  std::vector<Vec3> line;
  const double length = (increment.position - from).norm();
  const auto steps = static_cast<int>(std::ceil(length / 0.001)) + 1;
  for (int k = 0; k <= steps; ++k) line.push_back(from + (increment.position - from) * (double(k) / steps));
  check_path_zones(zones, line, true, [&](const Vec3&) {
    return "increment " + std::to_string(increment.seq) + ": the move to it";
  });
}

}  // namespace telerobot::control
