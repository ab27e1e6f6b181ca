#pragma once
// Geometric end-effector paths parametrised by arc length s (metres): straight lines and
// circular arcs joined tangentially, plus "stop vertices" where the direction jumps and
// the arm must be at rest.
#include <vector>

#include "telerobot/arm/kinematics.hpp"

namespace telerobot::planner {

using arm::Vec3;

struct PathPoint {
  Vec3 p;    // position
  Vec3 dp;   // dp/ds, unit tangent
  Vec3 ddp;  // d2p/ds2, curvature vector
};

struct PathPiece {
  enum class Kind { line, arc } kind = Kind::line;
  double s0 = 0.0;           // arc length where the piece starts
  double length = 0.0;       // m
  double speed_limit = 0.0;  // m/s on this piece
  // line: from `a` along unit `dir`. arc: centre `a`, radius, start direction e1, in-plane e2.
  Vec3 a = Vec3::Zero();
  Vec3 dir = Vec3::Zero();
  Vec3 e1 = Vec3::Zero();
  Vec3 e2 = Vec3::Zero();
  double radius = 0.0;
  bool stop_at_end = false;  // the arm must be at rest where this piece ends
  int leg = 0;               // index of the waypoint leg (0 = first waypoint to second)

  PathPoint at(double local_s) const noexcept;
  // at(local_s).p alone, for sampling.
  Vec3 point_at(double local_s) const noexcept;
};

class Path {
 public:
  void add_line(const Vec3& from, const Vec3& to, double speed_limit, int leg, bool stop_at_end);
  void add_arc(const Vec3& centre, double radius, const Vec3& e1, const Vec3& e2, double angle,
               double speed_limit, int leg);

  double length() const noexcept { return pieces_.empty() ? 0.0 : pieces_.back().s0 + pieces_.back().length; }
  const std::vector<PathPiece>& pieces() const noexcept { return pieces_; }
  bool empty() const noexcept { return pieces_.empty(); }
  // Piece holding arc length s (the later piece at a boundary), clamped to the path.
  std::size_t piece_at(double s, std::size_t hint = 0) const noexcept;
  PathPoint at(double s) const noexcept;
  Vec3 end() const noexcept;
  Vec3 start() const noexcept;

 private:
  std::vector<PathPiece> pieces_;
};

struct RoundedPath {
  Path path;
  std::vector<Vec3> corners;             // sharp corners that were rounded
  std::vector<double> corner_deviation;  // distance from the arc to each corner
};

// Lines between the waypoints with every interior corner replaced by a circular arc whose
// distance from the sharp corner is at most `allowance_m` (and whose tangent points stay
// within half of each adjacent line). A reversal (turn of nearly 180 degrees) cannot be
// rounded inside an allowance and becomes a stop vertex.
RoundedPath make_rounded_path(const std::vector<Vec3>& waypoints, double allowance_m, double speed_limit);

// Straight lines between the points; `stop_after[i]` makes the arm rest at point i+1.
// Vertices with a direction change larger than `max_blend_angle_rad` always become stops.
Path make_polyline(const Vec3& start, const std::vector<Vec3>& points,
                   const std::vector<double>& speed_limits, const std::vector<bool>& stop_after,
                   double max_blend_angle_rad = 0.01);

}  // namespace telerobot::planner
