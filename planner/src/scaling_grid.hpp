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

// Constant path acceleration on an interval of length ds, u = (x1 - x0) / (2 ds), must be
// feasible at both of its ends, on both sides of a point where two pieces meet. With one
// end's x given, every joint's limit at the other end bounds that end's x linearly (qdd =
// a u + b x), and the given end's range of u bounds it too: the feasible x form an interval,
// and its top is the least of the upper bounds, exact to rounding.
//
// Narrows [lo, hi] by |(a alpha_a + b alpha_b) x - a beta_a| <= amax on each side of g.
inline void narrow_by_joints(const GridPoint& g, const Vec3& amax, double alpha_a, double alpha_b,
                             double beta_a, double& lo, double& hi) {
  auto apply = [&](const Side& side) {
    for (Eigen::Index i = 0; i < 3; ++i) {
      const double alpha = side.a[i] * alpha_a + side.b[i] * alpha_b;
      const double beta = side.a[i] * beta_a, lim = amax[i];
      if (std::abs(alpha) < 1e-12) {
        if (std::abs(beta) > lim) lo = kInf;
        continue;
      }
      double l = (beta - lim) / alpha, h = (beta + lim) / alpha;
      if (alpha < 0) std::swap(l, h);
      lo = std::max(lo, l);
      hi = std::min(hi, h);
    }
  };
  apply(g.right);
  if (g.has_left) apply(g.left);
}

// The largest x1 <= cap at g1 reachable from x0 at g0 (ds > 0). False when none is.
inline bool largest_next_speed(const GridPoint& g0, const GridPoint& g1, double ds, const Vec3& amax,
                               double x0, double cap, double& x1) {
  double lo0, hi0;  // u's range at g0
  if (!(ds > 0.0) || !acceleration_range(g0, amax, x0, lo0, hi0)) return false;
  const double c = 0.5 / ds;
  double lo = std::max(0.0, x0 + 2.0 * ds * lo0), hi = std::min(cap, x0 + 2.0 * ds * hi0);
  narrow_by_joints(g1, amax, c, 1.0, c * x0, lo, hi);  // a u + b x1 = (a c + b) x1 - a c x0
  x1 = hi;
  return lo <= hi;
}

// The largest x0 <= cap at g0 from which x1 at g1 is reached (ds > 0). False when none is.
inline bool largest_previous_speed(const GridPoint& g0, const GridPoint& g1, double ds, const Vec3& amax,
                                   double x1, double cap, double& x0) {
  double lo1, hi1;  // u's range at g1
  if (!(ds > 0.0) || !acceleration_range(g1, amax, x1, lo1, hi1)) return false;
  const double c = 0.5 / ds;
  double lo = std::max(0.0, x1 - 2.0 * ds * hi1), hi = std::min(cap, x1 - 2.0 * ds * lo1);
  narrow_by_joints(g0, amax, -c, 1.0, -c * x1, lo, hi);  // a u + b x0 = (b - a c) x0 + a c x1
  x0 = hi;
  return lo <= hi;
}

// The limit curve: at every grid point the largest s_dot^2 at which some path acceleration
// is feasible, at most the point's x_cap. Replaces `mvc`.
void limit_curve(const std::vector<GridPoint>& grid, const Vec3& amax, std::vector<double>& mvc);

}  // namespace telerobot::planner::detail
