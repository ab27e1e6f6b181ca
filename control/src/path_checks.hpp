#pragma once
// Private: how a path or an increment is judged against the safety zones, with errors that
// name the place. Shared by planning (motion_planning.cpp) and the live session.
#include <functional>
#include <string>
#include <vector>

#include "telerobot/control/types.hpp"
#include "telerobot/core/safety_zones.hpp"

namespace telerobot::control {

std::string point_text(const Vec3& p);  // "(x, y, z)" in metres, 3 decimals

// Which leg of the polyline `waypoints` the point `p` lies on (nearest), 1-based.
std::size_t nearest_leg(const std::vector<Vec3>& waypoints, const Vec3& p);

// Refuses (Error unprocessable "safety_zone") a path whose points leave the safety zones. One
// that starts outside (an arm put there, or pushed there) may move back in when
// `may_start_outside`; once inside, it must stay. `where` names the part of the path.
void check_path_zones(const core::SafetyZones& zones, const std::vector<Vec3>& xs, bool may_start_outside,
                      const std::function<std::string(const Vec3&)>& where);

// An increment from `from`: its target inside, and the straight move to it (1 mm steps).
void check_increment_zones(const core::SafetyZones& zones, const Vec3& from, const Increment& increment);

}  // namespace telerobot::control
