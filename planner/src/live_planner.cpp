#include "telerobot/planner/live_planner.hpp"

#include <cmath>
#include <sstream>
#include <string>

#include "telerobot/error.hpp"

namespace telerobot::planner {

LivePlanner::LivePlanner(const arm::Kinematics& kinematics, const JointLimits& limits, double period_s,
                         double plan_ahead_s)
    : kinematics_(kinematics),
      scaler_(kinematics, limits, 0.95),
      period_s_(period_s),
      plan_ahead_s_(plan_ahead_s) {}

void LivePlanner::reset(const JointArray& q) {
  targets_.clear();
  reached_.clear();
  path_ = Path{};
  timed_ = TimedPath{};
  t_ = 0.0;
  moving_ = false;
  dirty_ = false;
  planned_ = 0;
  q_ = q;
  p_ = kinematics_.forward(q);
  speed_ = 0.0;
}

void LivePlanner::add(uint64_t seq, const Vec3& target, double velocity_m_s, bool stop_at_target) {
  const Vec3 from = targets_.empty() ? p_ : targets_.back().point;
  JointArray q{};
  // The target itself first: a point far out (1e308) must not reach the step count below.
  if (kinematics_.inverse_fast(target, q) != arm::IkStatus::ok) {
    throw Error(ErrorKind::unprocessable, "unreachable_waypoint",
                "increment " + std::to_string(seq) + ": " + kinematics_.inverse(target).message);
  }
  const double length = (target - from).norm();
  const auto steps = static_cast<int>(std::ceil(length / 0.001)) + 1;
  for (int k = 0; k <= steps; ++k) {
    const Vec3 p = from + (target - from) * (static_cast<double>(k) / steps);
    if (kinematics_.inverse_fast(p, q) != arm::IkStatus::ok) {
      const arm::IkResult why = kinematics_.inverse(p);
      throw Error(
          ErrorKind::unprocessable, "unreachable_waypoint",
          "increment " + std::to_string(seq) + ": the move to it passes a point where " + why.message);
    }
  }
  // A plan that ends at rest on the last target must take the new one in; one that stops
  // short of the queue's end is extended in commit() in time.
  if (planned_ == targets_.size()) dirty_ = true;
  targets_.push_back({seq, target, velocity_m_s, stop_at_target});
}

void LivePlanner::replan() {
  dirty_ = false;
  ++replans_;
  std::vector<Vec3> points;
  std::vector<double> speeds;
  std::vector<bool> stops;
  double nominal_s = 0.0;
  Vec3 from = p_;
  for (const Target& t : targets_) {
    if (plan_ahead_s_ > 0.0 && nominal_s >= plan_ahead_s_) break;
    points.push_back(t.point);
    speeds.push_back(t.velocity);
    stops.push_back(t.stop);
    nominal_s += (t.point - from).norm() / std::max(t.velocity, 1e-6);
    from = t.point;
  }
  planned_ = points.size();
  path_ = make_polyline(p_, points, speeds, stops);
  t_ = 0.0;
  hint_ = 0;
  joint_hint_ = 0;
  if (path_.empty()) {
    // Every planned target is where the arm already is.
    for (std::size_t i = 0; i < planned_; ++i)
      reached_.push_back({targets_[i].seq, committed_ == 0 ? 0 : committed_ - 1});
    targets_.erase(targets_.begin(), targets_.begin() + static_cast<std::ptrdiff_t>(planned_));
    planned_ = 0;
    moving_ = false;
    if (!targets_.empty()) replan();  // the ones beyond
    return;
  }
  timed_ = scaler_.scale(path_, speed_, [&](int leg) {
    return "increment " + std::to_string(targets_[static_cast<std::size_t>(leg)].seq);
  });
  // When each target is reached on this plan: at the end of the pieces of its leg.
  double s_end = 0.0;
  std::size_t piece = 0;
  const auto& pieces = path_.pieces();
  for (std::size_t i = 0; i < planned_; ++i) {
    while (piece < pieces.size() && pieces[piece].leg <= static_cast<int>(i)) {
      s_end = pieces[piece].s0 + pieces[piece].length;
      ++piece;
    }
    targets_[i].reach_time = i + 1 == planned_ ? timed_.duration_s() : timed_.time_at(s_end - 1e-12);
  }
  moving_ = true;
}

std::size_t LivePlanner::commit(std::size_t count, std::vector<LiveSample>& out) {
  if (dirty_) replan();
  std::size_t made = 0;
  while (made < count && moving_) {
    // Extend the plan over the targets beyond it while half of its look-ahead is still left.
    if (planned_ < targets_.size() && timed_.duration_s() - t_ < 0.5 * plan_ahead_s_) replan();
    const double t = t_ + period_s_;
    double s = 0.0, s_dot = 0.0;
    const bool last = t >= timed_.duration_s();
    timed_.state_at(t, s, s_dot, hint_);
    const double at = last ? path_.length() : s;
    const PathPoint pp = path_.at(at);
    timed_.joints_at(at, joint_hint_, q_);
    p_ = pp.p;
    speed_ = last ? 0.0 : s_dot;
    t_ = t;
    out.push_back({q_, p_});
    ++made;
    while (planned_ > 0 && (targets_.front().reach_time <= t + 1e-12 || last)) {
      reached_.push_back({targets_.front().seq, committed_});
      targets_.pop_front();
      --planned_;
    }
    ++committed_;
    if (last) {
      moving_ = false;
      if (!targets_.empty()) replan();  // cannot happen (extended before): never strand a target
    }
  }
  return made;
}

std::vector<ReachedIncrement> LivePlanner::take_reached() {
  std::vector<ReachedIncrement> out;
  out.swap(reached_);
  return out;
}

}  // namespace telerobot::planner
