#pragma once
// Low-level supervisory control (the paper's L1-L3, without its waiting): live increments
// become a continuous stream of samples, committed a short horizon ahead of the loop.
// Every increment runs at its uniform velocity; the plan always ends at rest on the last
// increment received, so the arm never passes it, and it comes to rest there within the
// joint limits whenever the queue runs dry. Targets marked `stop` (move_and_wait) and
// sharp corners are reached at rest; collinear increments are blended.
#include <cstdint>
#include <deque>
#include <vector>

#include "telerobot/planner/path.hpp"
#include "telerobot/planner/time_scaling.hpp"

namespace telerobot::planner {

struct LiveSample {
  JointArray q{};
  Vec3 x = Vec3::Zero();
};

struct ReachedIncrement {
  uint64_t seq = 0;
  uint64_t sample = 0;  // index of the committed sample at which the increment is reached
};

class LivePlanner {
 public:
  // The plan covers the queued targets up to `plan_ahead_s` of their nominal time (length at
  // the assigned velocity) and is extended when less than half of that is left, so a replan
  // costs the same with 5 targets queued or 250: what lies further ahead cannot change the
  // samples committed before the extension (the arm brakes well within it). 0: every target.
  static constexpr double kPlanAheadS = 2.0;
  LivePlanner(const arm::Kinematics& kinematics, const JointLimits& limits, double period_s,
              double plan_ahead_s = kPlanAheadS);

  // Forget every target and rest at q.
  void reset(const JointArray& q);

  // Queues a target. Throws Error(unprocessable, "unreachable_waypoint") when the straight
  // move from the previous target leaves the workspace; nothing changes then.
  void add(uint64_t seq, const Vec3& target, double velocity_m_s, bool stop_at_target);

  // Appends up to `count` newly committed samples to `out`; returns how many.
  std::size_t commit(std::size_t count, std::vector<LiveSample>& out);

  // Increments whose target sample has been committed since the last call.
  std::vector<ReachedIncrement> take_reached();

  bool at_rest() const noexcept { return targets_.empty() && !moving_; }
  std::size_t queued() const noexcept { return targets_.size(); }
  // Targets the current plan reaches (the rest are queued beyond it); for tests.
  std::size_t planned() const noexcept { return planned_; }
  // Plans made so far; for tests and benchmarks.
  uint64_t replans() const noexcept { return replans_; }
  uint64_t committed() const noexcept { return committed_; }
  const Vec3& position() const noexcept { return p_; }
  const JointArray& joints() const noexcept { return q_; }

 private:
  struct Target {
    uint64_t seq;
    Vec3 point;
    double velocity;
    bool stop;
    double reach_time = 0.0;  // on the current plan
  };
  void replan();

  const arm::Kinematics& kinematics_;
  TimeScaler scaler_;
  double period_s_;
  double plan_ahead_s_;
  std::deque<Target> targets_;
  std::size_t planned_ = 0;  // targets_[0, planned_) are on the current plan
  uint64_t replans_ = 0;
  std::vector<ReachedIncrement> reached_;
  Path path_;
  TimedPath timed_;
  double t_ = 0.0;  // time of the last committed sample on the current plan
  std::size_t hint_ = 0, joint_hint_ = 0;
  bool dirty_ = false;
  bool moving_ = false;
  Vec3 p_ = Vec3::Zero();  // last committed point
  JointArray q_{};
  double speed_ = 0.0;  // path speed at the last committed sample
  uint64_t committed_ = 0;
};

}  // namespace telerobot::planner
