#pragma once
// Points and vectors in the robot base frame (metres).
#include <Eigen/Dense>

namespace telerobot {

using Vec3 = Eigen::Vector3d;

}  // namespace telerobot
