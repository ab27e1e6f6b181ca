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

// Joint-space coefficients of one side of a grid point: qdd = a * s_ddot + b * s_dot^2.
struct Side {
  Vec3 a = Vec3::Zero();
  Vec3 b = Vec3::Zero();
};

struct GridPoint {
  double s = 0.0;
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
  double max_grid_step_m = 1e-4;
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

// acceleration_range()'s decision for x inside an open bracket, from the constraints that
// can decide it there. Every bound acceleration_range() computes, (±lim - b * x) / a rounded
// at each step, is monotone in x (each rounding is), so over the bracket it lies between its
// values at the two ends; a lower bound that some other lower bound is at least as high as
// everywhere in the bracket never is the maximum (likewise for upper bounds and the minimum),
// and dropping it leaves every decision inside the bracket as it was. Near x* only the pair
// that meets there is left: two divisions per test instead of twelve.
class BracketedRange {
 public:
  BracketedRange(const GridPoint& g, const Vec3& amax, double x_lo, double x_hi) noexcept {
    Bound lower[6], upper[6];
    int n = 0;
    auto add = [&](const Side& side) {
      for (Eigen::Index i = 0; i < 3; ++i) {
        const double a = side.a[i], b = side.b[i], lim = amax[i];
        if (std::abs(a) < 1e-12) {
          degenerate_[degenerates_++] = {b, lim};
          continue;
        }
        // As acceleration_range(): l = (-lim - bx) / a, h = (lim - bx) / a, swapped for a < 0.
        lower[n] = make({a < 0 ? lim : -lim, b, a}, x_lo, x_hi);
        upper[n] = make({a < 0 ? -lim : lim, b, a}, x_lo, x_hi);
        ++n;
      }
    };
    add(g.right);
    if (g.has_left) add(g.left);
    for (int k = 0; k < n; ++k) {
      bool needed = true;  // no other lower bound is always at least as high
      for (int j = 0; j < n && needed; ++j) {
        if (j != k && (lower[j].min > lower[k].max || (lower[j].min == lower[k].max && j < k)))
          needed = false;
      }
      if (needed) lower_[lowers_++] = lower[k].term;
      needed = true;
      for (int j = 0; j < n && needed; ++j) {
        if (j != k && (upper[j].max < upper[k].min || (upper[j].max == upper[k].min && j < k)))
          needed = false;
      }
      if (needed) upper_[uppers_++] = upper[k].term;
    }
  }

  // acceleration_range(g, amax, x, lo, hi) for x inside the bracket.
  bool feasible(double x) const noexcept {
    double lo = -kInf, hi = kInf;
    for (int k = 0; k < degenerates_; ++k) {
      if (std::abs(degenerate_[k].b * x) > degenerate_[k].lim) lo = kInf;
    }
    for (int k = 0; k < lowers_; ++k) lo = std::max(lo, lower_[k].at(x));
    for (int k = 0; k < uppers_; ++k) hi = std::min(hi, upper_[k].at(x));
    return lo <= hi;
  }

 private:
  struct Term {  // (c - b * x) / a
    double c, b, a;
    double at(double x) const noexcept { return (c - b * x) / a; }
  };
  struct Bound {
    Term term;
    double min, max;  // over the bracket
  };
  struct Degenerate {
    double b, lim;
  };
  static Bound make(const Term& t, double x_lo, double x_hi) noexcept {
    const double u = t.at(x_lo), v = t.at(x_hi);
    return {t, std::min(u, v), std::max(u, v)};
  }

  Term lower_[6], upper_[6];
  Degenerate degenerate_[6];
  int lowers_ = 0, uppers_ = 0, degenerates_ = 0;
};

// The limit curve: at every grid point the largest s_dot^2 at which some path acceleration
// is feasible, at most the point's x_cap. Replaces `mvc`.
void limit_curve(const std::vector<GridPoint>& grid, const Vec3& amax, std::vector<double>& mvc);

}  // namespace telerobot::planner::detail
