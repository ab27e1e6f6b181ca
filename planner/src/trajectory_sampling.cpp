// The timed path sampled at the control period: the path point, and the joints between the
// grid's inverse kinematics (TimedPath::joints_at).
#include "telerobot/planner/time_scaling.hpp"

namespace telerobot::planner {

void TimeScaler::sample(const Path& path, const TimedPath& timed, double period_s, double t0,
                        Trajectory& out) const {
  out.period_s = period_s;
  const double duration = timed.duration_s();
  std::size_t hint = 0, piece_hint = 0, joint_hint = 0;
  auto push = [&](double s) {
    piece_hint = path.piece_at(s, piece_hint);
    const PathPiece& piece = path.pieces()[piece_hint];
    out.x.push_back(piece.point_at(s - piece.s0));
    // Written in place (a local array copied in waited on its stores).
    timed.joints_at(s, joint_hint, out.q.emplace_back());  // reachability was checked on the grid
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

}  // namespace telerobot::planner
