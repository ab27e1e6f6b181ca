#pragma once
// Internal to the time scaler: the grid of arc length it plans on, the joint-space
// coefficients at every grid point, and the feasible path acceleration there.
#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include "telerobot/planner/time_scaling.hpp"

namespace telerobot::planner::detail {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Joint-space coefficients of one side of a grid point: qdd = a * s_ddot + b * s_dot^2
// (a = q'(s), b = q''(s) on the piece of that side).
struct Side {
  Vec3 a = Vec3::Zero();
  Vec3 b = Vec3::Zero();
};

struct GridPoint {
  double s = 0.0;
  Vec3 q = Vec3::Zero();  // joint angles (inverse kinematics of the path point)
  Side left, right;
  bool has_left = false;
  double x_cap = kInf;  // upper bound on s_dot^2 from speed limits
};

// What the grid is built from.
struct GridInput {
  const arm::Kinematics& kinematics;
  const JointLimits& limits;  // the real limits (for the messages of refused lines)
  Vec3 vmax;                  // velocity limits, with the safety factor
  bool refuse_slow_lines = false;
  const TimeScaler::LegNamer& name_leg;
  double max_grid_step_m = 1e-3;
};

// Replaces `grid` by the grid points of `path` (every piece split into equal intervals, a
// shared point where two pieces meet). Throws as TimeScaler::scale.
void build_grid(const GridInput& in, const Path& path, std::vector<GridPoint>& grid);

// Feasible path acceleration range at (point, x): the intersection over joints and sides.
// False when it is empty.
inline bool acceleration_range(const GridPoint& g, const Vec3& amax, double x, double& lo, double& hi) {
  lo = -kInf;
  hi = kInf;
  auto apply = [&](const Side& side) {
    for (Eigen::Index i = 0; i < 3; ++i) {
      const double a = side.a[i], b = side.b[i] * x, lim = amax[i];
      if (std::abs(a) < 1e-12) {
        if (std::abs(b) > lim) lo = kInf;
        continue;
      }
      double l = (-lim - b) / a, h = (lim - b) / a;
      if (a < 0) std::swap(l, h);
      lo = std::max(lo, l);
      hi = std::min(hi, h);
    }
  };
  apply(g.right);
  if (g.has_left) apply(g.left);
  return lo <= hi;
}

// The limit curve: at every grid point the largest s_dot^2 at which some path acceleration
// is feasible, at most the point's x_cap. Replaces `mvc`.
void limit_curve(const std::vector<GridPoint>& grid, const Vec3& amax, std::vector<double>& mvc);

}  // namespace telerobot::planner::detail
