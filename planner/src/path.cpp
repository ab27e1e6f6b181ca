#include "telerobot/planner/path.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace telerobot::planner {
namespace {
constexpr double kMinPieceM = 1e-9;
}

PathPoint PathPiece::at(double local_s) const noexcept {
  local_s = std::clamp(local_s, 0.0, length);
  if (kind == Kind::line) return {a + dir * local_s, dir, Vec3::Zero()};
  const double phi = local_s / radius;
  const double c = std::cos(phi), s = std::sin(phi);
  return {a + radius * (c * e1 + s * e2), -s * e1 + c * e2, -(c * e1 + s * e2) / radius};
}

Vec3 PathPiece::point_at(double local_s) const noexcept {
  local_s = std::clamp(local_s, 0.0, length);
  if (kind == Kind::line) return a + dir * local_s;
  const double phi = local_s / radius;
  return a + radius * (std::cos(phi) * e1 + std::sin(phi) * e2);
}

void Path::add_line(const Vec3& from, const Vec3& to, double speed_limit, int leg, bool stop_at_end) {
  const double len = (to - from).norm();
  if (len < kMinPieceM) {
    if (stop_at_end && !pieces_.empty()) pieces_.back().stop_at_end = true;
    return;
  }
  PathPiece piece;
  piece.kind = PathPiece::Kind::line;
  piece.s0 = length();
  piece.length = len;
  piece.speed_limit = speed_limit;
  piece.a = from;
  piece.dir = (to - from) / len;
  piece.leg = leg;
  piece.stop_at_end = stop_at_end;
  pieces_.push_back(piece);
}

void Path::add_arc(const Vec3& centre, double radius, const Vec3& e1, const Vec3& e2, double angle,
                   double speed_limit, int leg) {
  if (radius * angle < kMinPieceM) return;
  PathPiece piece;
  piece.kind = PathPiece::Kind::arc;
  piece.s0 = length();
  piece.length = radius * angle;
  piece.speed_limit = speed_limit;
  piece.a = centre;
  piece.radius = radius;
  piece.e1 = e1;
  piece.e2 = e2;
  piece.leg = leg;
  pieces_.push_back(piece);
}

std::size_t Path::piece_at(double s, std::size_t hint) const noexcept {
  if (pieces_.empty()) return 0;
  std::size_t i = std::min(hint, pieces_.size() - 1);
  while (i > 0 && s < pieces_[i].s0) --i;
  while (i + 1 < pieces_.size() && s >= pieces_[i + 1].s0) ++i;
  return i;
}

PathPoint Path::at(double s) const noexcept {
  const PathPiece& piece = pieces_[piece_at(s)];
  return piece.at(s - piece.s0);
}

Vec3 Path::start() const noexcept {
  return pieces_.front().at(0.0).p;
}
Vec3 Path::end() const noexcept {
  return pieces_.back().at(pieces_.back().length).p;
}

RoundedPath make_rounded_path(const std::vector<Vec3>& waypoints, double allowance_m, double speed_limit) {
  RoundedPath out;
  const std::size_t n = waypoints.size();
  // Tangent length and radius of the arc at every interior waypoint.
  std::vector<double> tangent(n, 0.0), radius(n, 0.0), turn(n, 0.0);
  std::vector<bool> reversal(n, false);
  for (std::size_t i = 1; i + 1 < n; ++i) {
    const Vec3 in = waypoints[i] - waypoints[i - 1];
    const Vec3 outv = waypoints[i + 1] - waypoints[i];
    if (in.norm() < kMinPieceM || outv.norm() < kMinPieceM) continue;
    const Vec3 d1 = in.normalized(), d2 = outv.normalized();
    const double alpha = std::acos(std::clamp(d1.dot(d2), -1.0, 1.0));
    turn[i] = alpha;
    if (alpha < 1e-6) continue;
    if (alpha > std::numbers::pi - 1e-3) {
      reversal[i] = true;
      continue;
    }
    const double half = alpha / 2.0;
    // A hair inside the allowance: sampled points of the arc must not poke out of it.
    double r = allowance_m * (1.0 - 1e-3) / (1.0 / std::cos(half) - 1.0);
    double t = r * std::tan(half);
    const double t_max = 0.5 * std::min(in.norm(), outv.norm());
    if (t > t_max) {
      t = t_max;
      r = t / std::tan(half);
    }
    tangent[i] = t;
    radius[i] = r;
  }
  Vec3 cursor = waypoints.front();
  for (std::size_t i = 0; i + 1 < n; ++i) {
    const Vec3 d = (waypoints[i + 1] - waypoints[i]).normalized();
    const Vec3 line_end = waypoints[i + 1] - d * tangent[i + 1];
    const bool stop = (i + 2 == n) || reversal[i + 1];
    out.path.add_line(cursor, line_end, speed_limit, static_cast<int>(i), stop);
    cursor = line_end;
    if (i + 2 < n && tangent[i + 1] > 0.0) {
      const Vec3& corner = waypoints[i + 1];
      const Vec3 d2 = (waypoints[i + 2] - corner).normalized();
      const Vec3 normal = (d2 - d.dot(d2) * d).normalized();
      const double r = radius[i + 1];
      const Vec3 centre = line_end + normal * r;
      out.path.add_arc(centre, r, -normal, d, turn[i + 1], speed_limit, static_cast<int>(i + 1));
      cursor = corner + d2 * tangent[i + 1];
      out.corners.push_back(corner);
      out.corner_deviation.push_back((corner - centre).norm() - r);
    }
  }
  return out;
}

Path make_polyline(const Vec3& start, const std::vector<Vec3>& points,
                   const std::vector<double>& speed_limits, const std::vector<bool>& stop_after,
                   double max_blend_angle_rad) {
  Path path;
  Vec3 from = start;
  for (std::size_t i = 0; i < points.size(); ++i) {
    bool stop = stop_after[i] || i + 1 == points.size();
    if (!stop) {
      const Vec3 a = points[i] - from, b = points[i + 1] - points[i];
      if (a.norm() > kMinPieceM && b.norm() > kMinPieceM) {
        const double angle = std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0));
        stop = angle > max_blend_angle_rad;
      }
    }
    path.add_line(from, points[i], speed_limits[i], static_cast<int>(i), stop);
    from = points[i];
  }
  return path;
}

}  // namespace telerobot::planner
