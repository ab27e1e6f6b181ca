// The time scaler: the speed profile along the grid, a backward and a forward pass under
// the limit curve, repaired where an interval's constant acceleration breaks a limit.
#include <algorithm>
#include <cmath>
#include <functional>
#include <vector>

#include "scaling_grid.hpp"

namespace telerobot::planner {

using detail::GridPoint;
using detail::Side;

TimeScaler::TimeScaler(const arm::Kinematics& kinematics, const JointLimits& limits, double safety)
    : kinematics_(kinematics), limits_(limits), safety_(safety) {}

TimedPath TimeScaler::scale(const Path& path, double start_speed, const LegNamer& name_leg,
                            double max_grid_step_m) const {
  TimedPath out;
  if (path.empty()) return out;
  const Vec3 amax(limits_.max_acceleration[0] * safety_, limits_.max_acceleration[1] * safety_,
                  limits_.max_acceleration[2] * safety_);
  const Vec3 vmax(limits_.max_velocity[0] * safety_, limits_.max_velocity[1] * safety_,
                  limits_.max_velocity[2] * safety_);
  std::vector<GridPoint> grid;
  detail::build_grid({kinematics_, limits_, vmax, refuse_slow_lines_, name_leg, max_grid_step_m}, path, grid);
  std::vector<double> mvc;
  detail::limit_curve(grid, amax, mvc);
  const std::size_t n = grid.size();
  auto range = [&](const GridPoint& g, double x, double& lo, double& hi) {
    return detail::acceleration_range(g, amax, x, lo, hi);
  };

  // Where no x meets both ends (the limit curve bends between the points), a few rounds of
  // taking one end's range at the other's last value give an x the repair below mends.
  auto backward_rounds = [&](std::size_t k, double next) {
    const double ds = grid[k + 1].s - grid[k].s;
    double lo1, hi1;
    range(grid[k + 1], next, lo1, hi1);
    double u = std::min(lo1, 0.0);
    double xk = std::min(mvc[k], next - 2.0 * ds * u);
    for (int it = 0; it < 3; ++it) {
      double lo0, hi0;
      if (!range(grid[k], xk, lo0, hi0)) lo0 = 0.0;
      u = std::min(std::max(lo0, lo1), 0.0);
      const double again = std::min(mvc[k], next - 2.0 * ds * u);
      if (again == xk) break;  // a fixed point: the iterations left would give it again
      xk = again;
    }
    return std::max(0.0, xk);
  };
  auto forward_rounds = [&](std::size_t k, double xk, double back_next) {
    const double ds = grid[k + 1].s - grid[k].s;
    double lo0, hi0;
    range(grid[k], xk, lo0, hi0);
    double next = std::max(0.0, std::min(back_next, xk + 2.0 * ds * hi0));
    for (int it = 0; it < 3; ++it) {
      double lo1, hi1;
      if (!range(grid[k + 1], next, lo1, hi1)) break;
      const double u = std::min(hi0, hi1);
      const double again = std::max(0.0, std::min(back_next, xk + 2.0 * ds * u));
      if (again == next) break;  // a fixed point
      next = again;
    }
    return next;
  };
  // Each end's x from the other's: exact (largest_next_speed and largest_previous_speed in
  // scaling_grid.hpp), the rounds above only where no x is feasible.
  auto backward = [&](std::size_t k, double next) {  // back[k] from back[k + 1]
    double xk;
    return detail::largest_previous_speed(grid[k], grid[k + 1], grid[k + 1].s - grid[k].s, amax, next, mvc[k],
                                          xk)
               ? xk
               : backward_rounds(k, next);
  };
  auto forward = [&](std::size_t k, double xk, double back_next) {  // x[k + 1] from x[k]
    double next;
    return detail::largest_next_speed(grid[k], grid[k + 1], grid[k + 1].s - grid[k].s, amax, xk, back_next,
                                      next)
               ? next
               : forward_rounds(k, xk, back_next);
  };
  const Vec3 accel_ok(amax[0] / safety_ * 0.999, amax[1] / safety_ * 0.999, amax[2] / safety_ * 0.999);
  auto joint_ok = [&](const GridPoint& g, double xx, double u) {
    auto side_ok = [&](const Side& side) {
      for (Eigen::Index i = 0; i < 3; ++i) {
        if (std::abs(side.a[i] * u + side.b[i] * xx) > accel_ok[i]) return false;
      }
      return true;
    };
    return side_ok(g.right) && (!g.has_left || side_ok(g.left));
  };
  auto interval_ok = [&](std::size_t k, const std::vector<double>& xs) {
    const double ds = grid[k + 1].s - grid[k].s;
    const double u = ds > 0.0 ? (xs[k + 1] - xs[k]) / (2.0 * ds) : 0.0;
    return joint_ok(grid[k], xs[k], u) && joint_ok(grid[k + 1], xs[k + 1], u);
  };

  // Every pass gives what planning the whole grid again would give, but recomputes only
  // where it can differ: back[k] depends on mvc[k] and back[k + 1] alone, x[k + 1] on x[k]
  // and back[k + 1], so a change stops spreading where a value comes out as before. (The
  // whole grid planned again 6 times cost two thirds of planning a 100-waypoint path.)
  std::vector<double> back(n), x(n);
  std::vector<std::size_t> lowered, back_changed, violated, still, rechecked;  // grid and interval indices
  std::vector<char> recheck(n, 0);
  for (int repair = 0; repair < 30; ++repair) {
    check_planning_stopped();
    const bool first = repair == 0;
    rechecked.clear();
    // Backward from every lowered point (first pass: from the end), descending.
    back_changed.clear();
    if (first) {
      back[n - 1] = mvc[n - 1];
      for (std::size_t k = n - 1; k-- > 0;) back[k] = backward(k, back[k + 1]);
    } else {
      std::sort(lowered.begin(), lowered.end(), std::greater<>());
      lowered.erase(std::unique(lowered.begin(), lowered.end()), lowered.end());
      std::size_t li = 0;
      while (li < lowered.size()) {
        std::size_t k = lowered[li];
        while (true) {
          const double b = k == n - 1 ? mvc[n - 1] : backward(k, back[k + 1]);
          const bool is_lowered = li < lowered.size() && lowered[li] == k;
          if (is_lowered) ++li;
          if (b != back[k]) {
            back[k] = b;
            back_changed.push_back(k);
          } else if (!is_lowered) {
            break;  // as before, and nothing below changes until the next lowered point
          }
          if (k == 0) break;
          --k;
          if (li < lowered.size() && lowered[li] > k) ++li;  // already passed
        }
      }
      std::reverse(back_changed.begin(), back_changed.end());
    }
    // Forward from every changed back[j] (first pass: from the start), ascending.
    auto changed_x = [&](std::size_t j) {  // the intervals ending and starting at point j
      for (std::size_t k : {j - 1, j}) {
        if (k < n - 1 && !recheck[k]) {  // j - 1 wraps for j == 0
          recheck[k] = 1;
          rechecked.push_back(k);
        }
      }
    };
    if (first) {
      x[0] = std::min(start_speed * start_speed, back[0]);
      for (std::size_t k = 0; k + 1 < n; ++k) x[k + 1] = forward(k, x[k], back[k + 1]);
    } else {
      std::size_t bi = 0;
      while (bi < back_changed.size()) {
        std::size_t j = back_changed[bi];  // x[j] is computed again
        while (j < n) {
          const double xj =
              j == 0 ? std::min(start_speed * start_speed, back[0]) : forward(j - 1, x[j - 1], back[j]);
          const bool is_changed = bi < back_changed.size() && back_changed[bi] == j;
          if (is_changed) ++bi;
          if (xj != x[j]) {
            x[j] = xj;
            changed_x(j);
          } else if (!is_changed) {
            break;
          }
          ++j;
          while (bi < back_changed.size() && back_changed[bi] < j) ++bi;
        }
      }
    }

    // Where an interval's constant acceleration still breaks a limit at one of its ends
    // (the limit curve bends between grid points), lower the limit curve there and plan again.
    still.clear();
    if (first) {
      for (std::size_t k = 0; k + 1 < n; ++k) {
        if (!interval_ok(k, x)) still.push_back(k);
      }
    } else {
      for (std::size_t k : violated) {
        if (!recheck[k]) still.push_back(k);  // its ends did not change
      }
      for (std::size_t k : rechecked) {
        recheck[k] = 0;
        if (!interval_ok(k, x)) still.push_back(k);
      }
    }
    violated.swap(still);
    if (violated.empty()) break;
    lowered.clear();
    auto lower = [&](std::size_t k) {
      const double value = std::min(mvc[k], 0.9 * x[k]);
      if (value != mvc[k]) {
        mvc[k] = value;
        lowered.push_back(k);
      }
    };
    for (std::size_t k : violated) {
      lower(k);
      lower(k + 1);
    }
  }

  out.s_.resize(n);
  out.x_ = std::move(x);
  out.t_.resize(n);
  out.t_[0] = 0.0;
  for (std::size_t k = 0; k < n; ++k) out.s_[k] = grid[k].s;
  // The joints between grid points: the cubic Hermite through the grid's inverse kinematics
  // and q'(s) on the interval's piece (TimedPath::joints_at), as polynomial coefficients.
  out.joints_.resize(n > 0 ? n - 1 : 0);
  out.per_length_.resize(n > 0 ? n - 1 : 0);
  for (std::size_t k = 0; k + 1 < n; ++k) {
    const GridPoint& g0 = grid[k];
    const GridPoint& g1 = grid[k + 1];
    const double h = g1.s - g0.s;
    const Vec3 m0 = g0.right.a * h, m1 = (g1.has_left ? g1.left.a : g1.right.a) * h;
    const Vec3 dq = g1.q - g0.q;
    out.joints_[k] = {{g0.q, m0, 3.0 * dq - 2.0 * m0 - m1, m0 + m1 - 2.0 * dq}};
    out.per_length_[k] = h > 0.0 ? 1.0 / h : 0.0;
  }
  out.v_.resize(n > 0 ? n - 1 : 0);
  out.u_.resize(n > 0 ? n - 1 : 0);
  for (std::size_t k = 0; k + 1 < n; ++k) {
    const double ds = out.s_[k + 1] - out.s_[k];
    const double v = std::sqrt(out.x_[k]) + std::sqrt(out.x_[k + 1]);
    out.t_[k + 1] = out.t_[k] + (v > 1e-12 ? 2.0 * ds / v : 0.0);
    out.v_[k] = std::sqrt(out.x_[k]);
    out.u_[k] = ds > 0.0 ? (out.x_[k + 1] - out.x_[k]) / (2.0 * ds) : 0.0;
  }
  return out;
}

}  // namespace telerobot::planner
