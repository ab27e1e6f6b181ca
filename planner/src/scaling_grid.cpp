// The time scaler's grid: inverse kinematics, Jacobian and its derivative along the path at
// every grid point, and the speed caps the assigned speed and the joint velocities set.
#include "scaling_grid.hpp"

#include "lu3.hpp"

#include <sstream>
#include <string>

#include "telerobot/error.hpp"

namespace telerobot::planner::detail {
namespace {

constexpr std::size_t kMinIntervalsPerPiece = 8;
constexpr double kArcStepRad = 0.01;

std::string format_point(const Vec3& p) {
  std::ostringstream out;
  out.precision(3);
  out << std::fixed << "(" << p.x() << ", " << p.y() << ", " << p.z() << ")";
  return out.str();
}

Side side_at(const GridInput& in, const PathPiece& piece, double local_s, double& x_cap) {
  const PathPoint pp = piece.at(local_s);
  JointArray q{};
  const arm::IkStatus status = in.kinematics.inverse_fast(pp.p, q);
  if (status != arm::IkStatus::ok) {
    const arm::IkResult why = in.kinematics.inverse(pp.p);
    throw Error(ErrorKind::unprocessable, "unreachable_waypoint",
                in.name_leg(piece.leg) + " passes " + format_point(pp.p) + ": " + why.message);
  }
  const arm::Mat3 jac = in.kinematics.jacobian(q);
  const Lu3 lu(jac);
  const Vec3 dq = lu.solve(pp.dp);
  // d(J)/ds * q' by a central difference of the Jacobian along q'.
  constexpr double h = 1e-6;
  JointArray qp{}, qm{};
  for (std::size_t i = 0; i < 3; ++i) {
    qp[i] = q[i] + h * dq[static_cast<Eigen::Index>(i)];
    qm[i] = q[i] - h * dq[static_cast<Eigen::Index>(i)];
  }
  const Vec3 jdot_dq = (in.kinematics.jacobian(qp) - in.kinematics.jacobian(qm)) / (2.0 * h) * dq;
  if (in.refuse_slow_lines && piece.kind == PathPiece::Kind::line) {
    for (Eigen::Index i = 0; i < 3; ++i) {
      const double needed = piece.speed_limit * std::abs(dq[i]);
      const double limit = in.limits.max_velocity[static_cast<std::size_t>(i)];
      if (needed > limit) {
        std::ostringstream msg;
        msg.precision(3);
        msg << in.name_leg(piece.leg) << ": at " << format_point(pp.p) << " the assigned speed of "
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
    if (std::abs(dq[i]) > 1e-12) x_cap = std::min(x_cap, std::pow(in.vmax[i] / std::abs(dq[i]), 2));
  }
  return side;
}

}  // namespace

void build_grid(const GridInput& in, const Path& path, std::vector<GridPoint>& grid) {
  const auto& pieces = path.pieces();
  grid.clear();
  // Intervals of every piece, counted first so that the grid is allocated once (growing it
  // point by point cost a quarter of the planning time in copies and page faults).
  std::vector<std::size_t> intervals(pieces.size());
  std::size_t points = 1;
  for (std::size_t p = 0; p < pieces.size(); ++p) {
    const PathPiece& piece = pieces[p];
    // On arcs the joint accelerations turn with the curvature vector: at least one grid point
    // every kArcStepRad of turn keeps the constraints between grid points.
    const double step = piece.kind == PathPiece::Kind::arc
                            ? std::min(in.max_grid_step_m, piece.radius * kArcStepRad)
                            : in.max_grid_step_m;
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
        g.right = side_at(in, piece, 0.0, g.x_cap);
        continue;
      }
      GridPoint g;
      g.s = piece.s0 + local;
      g.right = side_at(in, piece, local, g.x_cap);
      if (k == n && piece.stop_at_end) g.x_cap = 0.0;
      grid.push_back(g);
    }
  }
  grid.back().x_cap = 0.0;  // end at rest
}

}  // namespace telerobot::planner::detail
