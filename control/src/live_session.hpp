#pragma once
// Private: a low-level motion's live side. It takes increments (from a client, or from the
// built-in remote operator of a motion started by request), checks each before it is queued,
// plans them with the LivePlanner, and tells which are done once the loop has executed their
// last sample.
#include <cstdint>
#include <deque>
#include <memory>
#include <vector>

#include "telerobot/arm/kinematics.hpp"
#include "telerobot/control/simulated_operator.hpp"
#include "telerobot/control/types.hpp"
#include "telerobot/core/safety_zones.hpp"
#include "telerobot/planner/live_planner.hpp"

namespace telerobot::control {

// Throws Error(unprocessable "increment_too_large") when `increment` moves more than one
// increment may from `from`; returns the distance.
double check_increment_step(const Vec3& from, const Increment& increment);

class LiveSession {
 public:
  // `op`: the built-in remote operator of a motion started by request; none for a client session.
  LiveSession(const arm::Kinematics& kinematics, const core::SafetyZones& zones, planner::JointLimits limits,
              double period_s, const JointArray& q0, std::unique_ptr<SimulatedOperator> op = nullptr);

  // Checks the increment (newer seq, one increment's step, safety zones) and queues it; throws
  // Error and queues nothing when it is refused. Returns the distance it moves.
  double accept(const Increment& increment, uint64_t cycle);

  planner::LivePlanner& planner() noexcept { return planner_; }
  const planner::LivePlanner& planner() const noexcept { return planner_; }
  SimulatedOperator* op() noexcept { return op_.get(); }
  const SimulatedOperator* op() const noexcept { return op_.get(); }
  // Increments taken and not yet done.
  std::size_t outstanding() const noexcept { return planner_.queued() + done_at_.size(); }
  bool nothing_awaiting_execution() const noexcept { return done_at_.empty(); }

  // Targets the planner reached in what it committed: each is done once the loop executes the
  // stream index `base` + its sample; one reached before anything moved is done now (into
  // `done_now`: the arm already stands there).
  void note_reached(uint64_t base, std::vector<uint64_t>& done_now);
  // The increments the loop has now executed (stream index <= `last_index`), in order.
  void executed(int64_t last_index, std::vector<uint64_t>& done);
  // An increment is done: the operator hears of it.
  void done(uint64_t seq, uint64_t cycle);

  uint64_t last_seq() const noexcept { return last_seq_; }
  uint64_t done_seq() const noexcept { return done_seq_; }
  uint64_t accepted() const noexcept { return accepted_; }
  uint64_t last_activity_cycle() const noexcept { return last_activity_cycle_; }

 private:
  const core::SafetyZones& zones_;
  planner::LivePlanner planner_;
  std::unique_ptr<SimulatedOperator> op_;
  std::deque<std::pair<uint64_t, uint64_t>> done_at_;  // (stream index, seq)
  uint64_t last_seq_ = 0;
  uint64_t done_seq_ = 0;
  uint64_t accepted_ = 0;
  uint64_t last_activity_cycle_ = 0;
  Vec3 last_target_ = Vec3::Zero();
};

}  // namespace telerobot::control
