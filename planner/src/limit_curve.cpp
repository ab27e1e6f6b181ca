// The limit curve of the time scaler (the largest feasible s_dot^2 at every grid point).
#include <cmath>

#include "scaling_grid.hpp"

namespace telerobot::planner::detail {
namespace {

// x* of acceleration_range() in closed form: with c = b/a and w = lim/|a| per joint and side,
// the acceleration bounds are -w_i - c_i x <= u <= w_j - c_j x, feasible while
// (c_j - c_i) x <= w_i + w_j for every pair.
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
    const double cap = grid[k].x_cap;
    if (cap == 0.0 || acceleration_range(grid[k], amax, cap, lo, hi)) {
      mvc[k] = cap;
      continue;
    }
    // The feasible x are an interval [0, x*] (the constraints are linear in u and x), and x*
    // has a closed form: take it, or the first double a few ulps to a billionth below it that
    // tests feasible as rounded. Only where none does (a degenerate constraint), bisect.
    const double x_star = std::min(feasible_limit(grid[k], amax), cap);
    double found = -1.0;
    if (std::isfinite(x_star) && x_star > 0.0) {
      for (double shrink : {0.0, 1e-15, 1e-13, 1e-11, 1e-9}) {
        const double x = x_star * (1.0 - shrink);
        if (acceleration_range(grid[k], amax, x, lo, hi)) {
          found = x;
          break;
        }
      }
    }
    if (found < 0.0) {
      double a = 0.0, b = std::isfinite(cap) ? cap : 100.0;
      for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (a + b);
        (acceleration_range(grid[k], amax, mid, lo, hi) ? a : b) = mid;
      }
      found = a;
    }
    mvc[k] = found;
  }
}

}  // namespace telerobot::planner::detail
