#include "telerobot/core/safety_zones.hpp"

#include <cstdio>

namespace telerobot::core {

bool SafetyZones::allows(const Vec3& p, double slack) const noexcept {
  if (!enabled) return true;
  for (int i = 0; i < 3; ++i) {
    if (p[i] < workspace.min[i] - slack || p[i] > workspace.max[i] + slack) return false;
  }
  for (const ZoneBox& box : keep_out) {
    if (box.contains(p, -slack)) return false;
  }
  return true;
}

std::string SafetyZones::violation(const Vec3& p, double slack) const {
  if (!enabled) return {};
  static constexpr char kAxis[] = {'x', 'y', 'z'};
  char text[160];
  for (int i = 0; i < 3; ++i) {
    if (p[i] < workspace.min[i] - slack) {
      std::snprintf(text, sizeof text, "outside the workspace (%c below %.3f m)", kAxis[i], workspace.min[i]);
      return text;
    }
    if (p[i] > workspace.max[i] + slack) {
      std::snprintf(text, sizeof text, "outside the workspace (%c above %.3f m)", kAxis[i], workspace.max[i]);
      return text;
    }
  }
  for (const ZoneBox& box : keep_out) {
    if (box.contains(p, -slack)) return "inside keep-out zone '" + box.name + "'";
  }
  return {};
}

}  // namespace telerobot::core
