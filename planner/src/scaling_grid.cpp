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
// The joints between stations are a cubic Hermite, off by the step's fourth power: 0.05 rad
// keeps them within 2e-9 rad of the inverse kinematics (0.03 before the passes were exact,
// a fifth slower on 100 random waypoints; a coarser grid had given points at rest mid-path).
constexpr double kArcStepRad = 0.05;
constexpr double kEdgeStepM = 5e-5;

std::string format_point(const Vec3& p) {
  std::ostringstream out;
  out.precision(3);
  out << std::fixed << "(" << p.x() << ", " << p.y() << ", " << p.z() << ")";
  return out.str();
}

Side side_at(const GridInput& in, const PathPiece& piece, double local_s, Vec3& q_out, double& x_cap) {
  const PathPoint pp = piece.at(local_s);
  JointArray q{};
  arm::PoseTrig trig;
  const arm::IkStatus status = in.kinematics.inverse_fast(pp.p, q, trig);
  if (status != arm::IkStatus::ok) {
    const arm::IkResult why = in.kinematics.inverse(pp.p);
    throw Error(ErrorKind::unprocessable, "unreachable_waypoint",
                in.name_leg(piece.leg) + " passes " + format_point(pp.p) + ": " + why.message);
  }
  q_out = Vec3(q[0], q[1], q[2]);
  const arm::Mat3 jac = in.kinematics.jacobian(trig);
  const Lu3 lu(jac);
  const Vec3 dq = lu.solve(pp.dp);
  // p'' = J q'' + J'(q, q') q', so q'' = J^-1 (p'' - J'(q, q') q').
  const Vec3 jdot_dq = in.kinematics.jacobian_rate_times(trig, dq);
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

// Appends the stations of `piece` (0 and its length included). On arcs the joint
// accelerations turn with the curvature vector: a station at least every kArcStepRad of turn
// keeps the constraints between them. Where two pieces meet, the interval on either side
// must suit both pieces' constraints at once, which slows the path over that interval: the
// steps grow by half from kEdgeStepM at either end up to the piece's step, so that the slowing is
// as short as on a grid of kEdgeStepM throughout, at a fraction of its points.
void piece_stations(const GridInput& in, const PathPiece& piece, std::vector<double>& out) {
  const double length = piece.length;
  const double step = piece.kind == PathPiece::Kind::arc
                          ? std::min(in.max_grid_step_m, piece.radius * kArcStepRad)
                          : in.max_grid_step_m;
  const double edge_step = std::min(kEdgeStepM, step);
  double edge[64];  // distances from an end, growing steps, below half the piece
  int edges = 0;
  for (double d = edge_step, h = edge_step; h < step && d < 0.25 * length && edges < 64; h *= 1.5, d += h)
    edge[edges++] = d;
  const double reach = edges > 0 ? edge[edges - 1] : 0.0;
  const double middle = length - 2.0 * reach;
  const auto n = std::max<std::size_t>(edges > 0 ? 1 : kMinIntervalsPerPiece,
                                       static_cast<std::size_t>(std::ceil(middle / step)));
  out.push_back(0.0);
  for (int i = 0; i < edges; ++i) out.push_back(edge[i]);
  for (std::size_t k = 1; k < n; ++k)
    out.push_back(reach + middle * static_cast<double>(k) / static_cast<double>(n));
  if (edges > 0) out.push_back(length - reach);
  for (int i = edges - 2; i >= 0; --i) out.push_back(length - edge[i]);
  out.push_back(length);
}

}  // namespace

void build_grid(const GridInput& in, const Path& path, std::vector<GridPoint>& grid) {
  const auto& pieces = path.pieces();
  grid.clear();
  // Every piece's stations (arc lengths from its start), worked out first so that the grid
  // is allocated once (growing it point by point cost a quarter of the planning time in
  // copies and page faults).
  std::vector<double> stations;
  std::vector<std::size_t> first(pieces.size() + 1, 0);
  for (std::size_t p = 0; p < pieces.size(); ++p) {
    first[p] = stations.size();
    piece_stations(in, pieces[p], stations);
  }
  first[pieces.size()] = stations.size();
  grid.reserve(stations.size());
  for (std::size_t p = 0; p < pieces.size(); ++p) {
    check_planning_stopped();
    const PathPiece& piece = pieces[p];
    for (std::size_t i = first[p]; i < first[p + 1]; ++i) {
      const double local = stations[i];
      if (i == first[p] && p > 0) {
        // Shared boundary with the previous piece: add this piece's side to it.
        GridPoint& g = grid.back();
        g.left = g.right;
        g.has_left = true;
        g.right = side_at(in, piece, 0.0, g.q, g.x_cap);
        continue;
      }
      GridPoint g;
      g.s = piece.s0 + local;
      g.right = side_at(in, piece, local, g.q, g.x_cap);
      if (i + 1 == first[p + 1] && piece.stop_at_end) g.x_cap = 0.0;
      grid.push_back(g);
    }
  }
  grid.back().x_cap = 0.0;  // end at rest
}

}  // namespace telerobot::planner::detail
