// The limit curve of the time scaler (the largest feasible s_dot^2 at every grid point).
#include <cmath>

#include "scaling_grid.hpp"

namespace telerobot::planner::detail {
namespace {

constexpr double kBracket = 1e-9;  // relative half width of the bracket around the limit curve

// x* of acceleration_range() in closed form: with c = b/a and w = lim/|a| per joint and side,
// the acceleration bounds are -w_i - c_i x <= u <= w_j - c_j x, feasible while
// (c_j - c_i) x <= w_i + w_j for every pair. Only a guess for the bisection's bracket.
double feasible_limit(const GridPoint& g, const Vec3& amax) {
  double c[6], w[6];
  int m = 0;
  double limit = kInf;
  auto add = [&](const Side& side) {
    for (Eigen::Index i = 0; i < 3; ++i) {
      const double a = side.a[i], b = side.b[i], lim = amax[i];
      if (std::abs(a) < 1e-12) {
        if (b != 0.0) limit = std::min(limit, lim / std::abs(b));
        continue;
      }
      c[m] = b / a;
      w[m] = lim / std::abs(a);
      ++m;
    }
  };
  add(g.right);
  if (g.has_left) add(g.left);
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < m; ++j) {
      if (c[j] > c[i]) limit = std::min(limit, (w[i] + w[j]) / (c[j] - c[i]));
    }
  }
  return limit;
}

}  // namespace

void limit_curve(const std::vector<GridPoint>& grid, const Vec3& amax, std::vector<double>& mvc) {
  const std::size_t n = grid.size();
  mvc.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    double lo, hi;
    double cap = grid[k].x_cap;
    if (cap == 0.0 || acceleration_range(grid[k], amax, cap, lo, hi)) {
      mvc[k] = cap;
      continue;
    }
    // The largest feasible x by bisection. The feasible x are an interval [0, x*] (the
    // constraints are linear in u and x), so once the bounds of a narrow bracket around x*
    // (solved in closed form) test feasible and infeasible, every midpoint outside the
    // bracket is decided by comparison and only those inside it are tested: the same
    // midpoints, the same decisions, the same result, in a fifth of the tests.
    const double x_star = feasible_limit(grid[k], amax);
    double below = 0.0, above = kInf;  // feasible at or below `below`, not at or above `above`
    if (std::isfinite(x_star) && x_star > 0.0) {
      const double lo_br = x_star * (1.0 - kBracket), hi_br = x_star * (1.0 + kBracket);
      if (acceleration_range(grid[k], amax, lo_br, lo, hi) &&
          !acceleration_range(grid[k], amax, hi_br, lo, hi)) {
        below = lo_br;
        above = hi_br;
      }
    }
    double a = 0.0, b = std::isfinite(cap) ? cap : 100.0;
    if (above < kInf) {
      // Every midpoint tested lies strictly inside (below, above).
      const BracketedRange inside(grid[k], amax, below, above);
      for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (a + b);
        const bool feasible = mid <= below || (mid < above && inside.feasible(mid));
        (feasible ? a : b) = mid;
      }
    } else {
      for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (a + b);
        const bool feasible = mid <= below || (mid < above && acceleration_range(grid[k], amax, mid, lo, hi));
        (feasible ? a : b) = mid;
      }
    }
    mvc[k] = a;
  }
}

}  // namespace telerobot::planner::detail
