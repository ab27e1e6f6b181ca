#include "telerobot/planner/time_scaling.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <functional>
#include <limits>
#include <sstream>

#include "telerobot/error.hpp"

namespace telerobot::planner {

namespace {
std::atomic<bool> g_stop_planning{false};
}  // namespace

void stop_planning() noexcept {
  g_stop_planning.store(true, std::memory_order_relaxed);
}

void check_planning_stopped() {
  if (g_stop_planning.load(std::memory_order_relaxed))
    throw Error(ErrorKind::unavailable, "shutting_down",
                "the server is shutting down; the plan was abandoned");
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr std::size_t kMinIntervalsPerPiece = 8;
constexpr double kArcStepRad = 0.01;
constexpr double kBracket = 1e-9;  // relative half width of the bracket around the limit curve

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

std::string format_point(const Vec3& p) {
  std::ostringstream out;
  out.precision(3);
  out << std::fixed << "(" << p.x() << ", " << p.y() << ", " << p.z() << ")";
  return out.str();
}

}  // namespace

void TimedPath::state_at(double t, double& s, double& s_dot, std::size_t& hint) const noexcept {
  if (t <= 0.0 || t_.size() < 2) {
    s = 0.0;
    s_dot = x_.empty() ? 0.0 : std::sqrt(x_.front());
    return;
  }
  if (t >= t_.back()) {
    s = s_.back();
    s_dot = 0.0;
    return;
  }
  std::size_t k = std::min(hint, t_.size() - 2);
  while (k > 0 && t_[k] > t) --k;
  while (k + 2 < t_.size() && t_[k + 1] <= t) ++k;
  hint = k;
  const double ds = s_[k + 1] - s_[k];
  const double v0 = std::sqrt(x_[k]);
  const double u = ds > 0.0 ? (x_[k + 1] - x_[k]) / (2.0 * ds) : 0.0;
  const double tau = t - t_[k];
  s = std::min(s_[k] + v0 * tau + 0.5 * u * tau * tau, s_[k + 1]);
  s_dot = std::max(0.0, v0 + u * tau);
}

double TimedPath::time_at(double s) const noexcept {
  const auto it = std::lower_bound(s_.begin(), s_.end(), s);
  if (it == s_.end()) return duration_s();
  return t_[static_cast<std::size_t>(it - s_.begin())];
}

double TimedPath::peak_speed() const noexcept {
  double peak = 0.0;
  for (double x : x_) peak = std::max(peak, std::sqrt(x));
  return peak;
}

TimeScaler::TimeScaler(const arm::Kinematics& kinematics, const JointLimits& limits, double safety)
    : kinematics_(kinematics), limits_(limits), safety_(safety) {}

TimedPath TimeScaler::scale(const Path& path, double start_speed, const LegNamer& name_leg,
                            double max_grid_step_m) const {
  TimedPath out;
  if (path.empty()) return out;
  std::vector<GridPoint> grid;
  const auto& pieces = path.pieces();
  const Vec3 amax(limits_.max_acceleration[0] * safety_, limits_.max_acceleration[1] * safety_,
                  limits_.max_acceleration[2] * safety_);
  const Vec3 vmax(limits_.max_velocity[0] * safety_, limits_.max_velocity[1] * safety_,
                  limits_.max_velocity[2] * safety_);

  auto side_at = [&](const PathPiece& piece, double local_s, double& x_cap) {
    const PathPoint pp = piece.at(local_s);
    JointArray q{};
    const arm::IkStatus status = kinematics_.inverse_fast(pp.p, q);
    if (status != arm::IkStatus::ok) {
      const arm::IkResult why = kinematics_.inverse(pp.p);
      throw Error(ErrorKind::unprocessable, "unreachable_waypoint",
                  name_leg(piece.leg) + " passes " + format_point(pp.p) + ": " + why.message);
    }
    const arm::Mat3 jac = kinematics_.jacobian(q);
    const Eigen::PartialPivLU<arm::Mat3> lu(jac);
    const Vec3 dq = lu.solve(pp.dp);
    // d(J)/ds * q' by a central difference of the Jacobian along q'.
    constexpr double h = 1e-6;
    JointArray qp{}, qm{};
    for (std::size_t i = 0; i < 3; ++i) {
      qp[i] = q[i] + h * dq[static_cast<Eigen::Index>(i)];
      qm[i] = q[i] - h * dq[static_cast<Eigen::Index>(i)];
    }
    const Vec3 jdot_dq = (kinematics_.jacobian(qp) - kinematics_.jacobian(qm)) / (2.0 * h) * dq;
    if (refuse_slow_lines_ && piece.kind == PathPiece::Kind::line) {
      for (Eigen::Index i = 0; i < 3; ++i) {
        const double needed = piece.speed_limit * std::abs(dq[i]);
        const double limit = limits_.max_velocity[static_cast<std::size_t>(i)];
        if (needed > limit) {
          std::ostringstream msg;
          msg.precision(3);
          msg << name_leg(piece.leg) << ": at " << format_point(pp.p) << " the assigned speed of "
              << piece.speed_limit << " m/s needs joint " << (i + 1) << " to turn at " << needed
              << " rad/s, above its limit of " << limit << " rad/s; lower the velocity";
          throw Error(ErrorKind::unprocessable, "limits_violated", msg.str());
        }
      }
    }
    Side side;
    side.a = dq;
    side.b = lu.solve(pp.ddp - jdot_dq);
    x_cap = std::min(x_cap, piece.speed_limit * piece.speed_limit);
    for (Eigen::Index i = 0; i < 3; ++i) {
      if (std::abs(dq[i]) > 1e-12) x_cap = std::min(x_cap, std::pow(vmax[i] / std::abs(dq[i]), 2));
    }
    return side;
  };

  // Intervals of every piece, counted first so that the grid is allocated once (growing it
  // point by point cost a quarter of the planning time in copies and page faults).
  std::vector<std::size_t> intervals(pieces.size());
  std::size_t points = 1;
  for (std::size_t p = 0; p < pieces.size(); ++p) {
    const PathPiece& piece = pieces[p];
    // On arcs the joint accelerations turn with the curvature vector: at least one grid point
    // every kArcStepRad of turn keeps the constraints between grid points.
    const double step = piece.kind == PathPiece::Kind::arc
                            ? std::min(max_grid_step_m, piece.radius * kArcStepRad)
                            : max_grid_step_m;
    intervals[p] = std::max<std::size_t>(kMinIntervalsPerPiece,
                                         static_cast<std::size_t>(std::ceil(piece.length / step)));
    points += intervals[p];
  }
  grid.reserve(points);
  for (std::size_t p = 0; p < pieces.size(); ++p) {
    check_planning_stopped();
    const PathPiece& piece = pieces[p];
    const std::size_t n = intervals[p];
    for (std::size_t k = 0; k <= n; ++k) {
      const double local = piece.length * static_cast<double>(k) / static_cast<double>(n);
      if (k == 0 && p > 0) {
        // Shared boundary with the previous piece: add this piece's side to it.
        GridPoint& g = grid.back();
        g.left = g.right;
        g.has_left = true;
        g.right = side_at(piece, 0.0, g.x_cap);
        continue;
      }
      GridPoint g;
      g.s = piece.s0 + local;
      g.right = side_at(piece, local, g.x_cap);
      if (k == n && piece.stop_at_end) g.x_cap = 0.0;
      grid.push_back(g);
    }
  }
  grid.back().x_cap = 0.0;  // end at rest

  // Feasible path acceleration range at (point, x): the intersection over joints and sides.
  auto range = [&](const GridPoint& g, double x, double& lo, double& hi) {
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
  };

  // x* of range() in closed form: with c = b/a and w = lim/|a| per joint and side, the
  // acceleration bounds are -w_i - c_i x <= u <= w_j - c_j x, feasible while
  // (c_j - c_i) x <= w_i + w_j for every pair. Only a guess for the bisection's bracket.
  auto feasible_limit = [&](const GridPoint& g) {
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
  };

  const std::size_t n = grid.size();
  std::vector<double> mvc(n);
  for (std::size_t k = 0; k < n; ++k) {
    double lo, hi;
    double cap = grid[k].x_cap;
    if (cap == 0.0 || range(grid[k], cap, lo, hi)) {
      mvc[k] = cap;
      continue;
    }
    // The largest feasible x by bisection. The feasible x are an interval [0, x*] (the
    // constraints are linear in u and x), so once the bounds of a narrow bracket around x*
    // (solved in closed form) test feasible and infeasible, every midpoint outside the
    // bracket is decided by comparison and only those inside it are tested: the same
    // midpoints, the same decisions, the same result, in a fifth of the tests.
    const double x_star = feasible_limit(grid[k]);
    double below = 0.0, above = kInf;  // feasible at or below `below`, not at or above `above`
    if (std::isfinite(x_star) && x_star > 0.0) {
      const double lo_br = x_star * (1.0 - kBracket), hi_br = x_star * (1.0 + kBracket);
      if (range(grid[k], lo_br, lo, hi) && !range(grid[k], hi_br, lo, hi)) {
        below = lo_br;
        above = hi_br;
      }
    }
    double a = 0.0, b = std::isfinite(cap) ? cap : 100.0;
    for (int it = 0; it < 60; ++it) {
      const double mid = 0.5 * (a + b);
      const bool feasible = mid <= below || (mid < above && range(grid[k], mid, lo, hi));
      (feasible ? a : b) = mid;
    }
    mvc[k] = a;
  }

  // Constant path acceleration on each interval must be feasible at both of its ends:
  // iterate the end point a few times so a constraint that changes along the interval
  // (entering or leaving an arc) is met on both sides.
  auto backward = [&](std::size_t k, double next) {  // back[k] from back[k + 1]
    const double ds = grid[k + 1].s - grid[k].s;
    double lo1, hi1;
    range(grid[k + 1], next, lo1, hi1);
    double u = std::min(lo1, 0.0);
    double xk = std::min(mvc[k], next - 2.0 * ds * u);
    for (int it = 0; it < 3; ++it) {
      double lo0, hi0;
      if (!range(grid[k], xk, lo0, hi0)) lo0 = 0.0;
      u = std::min(std::max(lo0, lo1), 0.0);
      xk = std::min(mvc[k], next - 2.0 * ds * u);
    }
    return std::max(0.0, xk);
  };
  auto forward = [&](std::size_t k, double xk, double back_next) {  // x[k + 1] from x[k]
    const double ds = grid[k + 1].s - grid[k].s;
    double lo0, hi0;
    range(grid[k], xk, lo0, hi0);
    double next = std::max(0.0, std::min(back_next, xk + 2.0 * ds * hi0));
    for (int it = 0; it < 3; ++it) {
      double lo1, hi1;
      if (!range(grid[k + 1], next, lo1, hi1)) break;
      const double u = std::min(hi0, hi1);
      next = std::max(0.0, std::min(back_next, xk + 2.0 * ds * u));
    }
    return next;
  };
  auto joint_ok = [&](const GridPoint& g, double xx, double u) {
    auto side_ok = [&](const Side& side) {
      for (Eigen::Index i = 0; i < 3; ++i) {
        if (std::abs(side.a[i] * u + side.b[i] * xx) > amax[i] / safety_ * 0.999) return false;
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
  std::vector<std::size_t> lowered, back_changed, violated, still;  // grid and interval indices
  std::vector<char> recheck(n, 0);
  for (int repair = 0; repair < 30; ++repair) {
    check_planning_stopped();
    const bool first = repair == 0;
    std::vector<std::size_t> rechecked;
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
  for (std::size_t k = 0; k + 1 < n; ++k) {
    const double ds = out.s_[k + 1] - out.s_[k];
    const double v = std::sqrt(out.x_[k]) + std::sqrt(out.x_[k + 1]);
    out.t_[k + 1] = out.t_[k] + (v > 1e-12 ? 2.0 * ds / v : 0.0);
  }
  return out;
}

void TimeScaler::sample(const Path& path, const TimedPath& timed, double period_s, double t0,
                        Trajectory& out) const {
  out.period_s = period_s;
  const double duration = timed.duration_s();
  std::size_t hint = 0, piece_hint = 0;
  JointArray q{};
  auto push = [&](double s) {
    piece_hint = path.piece_at(s, piece_hint);
    const PathPiece& piece = path.pieces()[piece_hint];
    const Vec3 p = piece.at(s - piece.s0).p;
    kinematics_.inverse_fast(p, q);  // reachability was checked on the grid
    out.q.push_back(q);
    out.x.push_back(p);
  };
  if (duration > t0 && period_s > 0.0) {
    const auto expected = out.q.size() + static_cast<std::size_t>((duration - t0) / period_s) + 2;
    out.q.reserve(expected);
    out.x.reserve(expected);
  }
  double t = t0;
  for (std::size_t k = 0; t < duration; t += period_s, ++k) {
    if (k % 8192 == 0) check_planning_stopped();
    double s, s_dot;
    timed.state_at(t, s, s_dot, hint);
    push(s);
  }
  push(path.length());
}

void finish(Trajectory& trajectory) {
  const std::size_t n = trajectory.q.size();
  // Written once (assign() would zero every element before it is computed).
  trajectory.qd.clear();
  trajectory.qd.reserve(n);
  for (std::size_t k = 0; k + 1 < n; ++k) {
    JointArray qd{};
    for (std::size_t i = 0; i < 3; ++i) {
      qd[i] = (trajectory.q[k + 1][i] - trajectory.q[k][i]) / trajectory.period_s;
    }
    trajectory.qd.push_back(qd);
  }
  if (n > 0) trajectory.qd.push_back(JointArray{});
}

LimitReport check_limits(const Trajectory& trajectory, const JointLimits& limits) {
  LimitReport report;
  const double T = trajectory.period_s;
  const auto& q = trajectory.q;
  for (std::size_t k = 0; k + 1 < q.size(); ++k) {
    for (std::size_t i = 0; i < 3; ++i) {
      const double v = std::abs(q[k + 1][i] - q[k][i]) / T / limits.max_velocity[i];
      if (v > report.peak_velocity_ratio) {
        report.peak_velocity_ratio = v;
        report.velocity_joint = static_cast<int>(i);
        report.velocity_sample = k;
      }
      if (k == 0) continue;
      const double a =
          std::abs(q[k + 1][i] - 2.0 * q[k][i] + q[k - 1][i]) / (T * T) / limits.max_acceleration[i];
      if (a > report.peak_acceleration_ratio) {
        report.peak_acceleration_ratio = a;
        report.acceleration_joint = static_cast<int>(i);
        report.acceleration_sample = k;
      }
    }
  }
  return report;
}

}  // namespace telerobot::planner
