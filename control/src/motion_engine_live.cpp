// Low-level supervisory control in the engine: live increments from clients and from the
// built-in remote operator go to the motion's LiveSession, and its planned samples to the
// motion's feeder, a short horizon ahead of the loop.
#include "active_motion.hpp"
#include "path_checks.hpp"
#include "telerobot/error.hpp"
#include "telerobot/planner/planners.hpp"

namespace telerobot::control {

bool MotionEngine::accept_increment(Active& motion, const Increment& increment, int64_t arrival_ns) {
  LiveSession& live = *motion.live;
  // The arm waits for this one: its first sample is the time from the wire to the loop.
  const bool awaited = live.planner().at_rest() && !motion.feeder.holding_tail() &&
                       static_cast<std::size_t>(motion.last_index + 1) >= motion.feeder.pushed();
  const double step = live.accept(increment, last_.cycle);
  if (awaited && arrival_ns != 0) motion.feeder.await(arrival_ns);
  if (!live.op()) {
    motion.info.path_length_m += step;
    motion.increments = {static_cast<int>(live.accepted())};
  }
  // More to do: a motion at rest at its end is settling again.
  if (motion.phase == MotionPhase::settled) motion.phase = MotionPhase::settling;
  return awaited;
}

IncrementAck MotionEngine::submit_increment(const Increment& increment, int64_t arrival_ns) {
  if (last_.mode == rt::LoopMode::estop || last_.mode == rt::LoopMode::fault) {
    throw Error(ErrorKind::conflict, "estop_active",
                "the controller is in emergency stop or fault; reset first");
  }
  if (active_ && active_->ending) {
    // The last session ended while idle: should its record be on disk by now, it ends here and
    // this increment opens the next session; otherwise require_can_start() says to retry.
    PumpOutput ended;
    reap_ending(ended, std::chrono::milliseconds(0), false);
    pending_events_.insert(pending_events_.end(), ended.events.begin(), ended.events.end());
  }
  if (active_ && active_->ending) require_can_start();
  if (active_ && (!active_->live || active_->live->op())) {
    throw Error(ErrorKind::conflict, "motion_running",
                "motion " + active_->info.id + " is running; live increments are taken when it has ended");
  }
  if (active_ && active_->stop) throw Error(ErrorKind::conflict, "motion_running", "the arm is stopping");
  if (active_ && active_->live->outstanding() >= options_.max_queued_increments) {
    throw Error(ErrorKind::too_many, "queue_full",
                "the controller already holds " + std::to_string(options_.max_queued_increments) +
                    " increments that have not finished; send the next one when an earlier one is done");
  }
  if (!active_) {
    require_can_start();
    // Validate against a scratch planner first so that a refused first increment opens nothing.
    const Vec3 here = kinematics_.forward(hold_position());
    check_increment_step(here, increment);
    check_increment_zones(robot_.safety, here, increment);
    planner::LivePlanner probe(kinematics_, limits_, robot_.control_period_s);
    probe.reset(hold_position());
    probe.add(increment.seq, increment.position, increment.velocity_m_s, false);
    Active& motion = open_motion(planner::Mode::low, increment.policy, PlanResult{});
    motion.info.live = true;
    motion.live.emplace(kinematics_, robot_.safety, limits_, robot_.control_period_s, hold_position());
    motion.waypoints.push_back(here);
  }
  Active& motion = *active_;
  if (accept_increment(motion, increment, arrival_ns) && motion.feeder.precomputed_pushed()) {
    // The arm waits for it: its first samples go into the loop's input now, as feed() does
    // (samples, then the start command that announces them), under the same lock the
    // feeder's rounds take, rather than at the feeder's next round: one wake-up of the feeder
    // less between the wire and the loop. Done-at indices and events follow at that round.
    const std::size_t fresh =
        motion.feeder.push_live(motion.live->planner(), static_cast<std::size_t>(motion.last_index + 1),
                                options_.live_horizon_cycles);
    if (fresh > 0)
      push_command({rt::CommandType::start, motion.feeder.tag(), static_cast<uint32_t>(fresh),
                    robot_.control_period_s});
  }
  return {increment.seq, active_->live->outstanding()};
}

void MotionEngine::halt_live(const std::string& reason) {
  if (active_ && active_->ending) return;  // over, the arm at rest
  if (active_ && active_->live && !active_->live->op()) {
    stop(reason);
    pending_events_.push_back(
        {"watchdog", active_->info.id, reason + "; live increments halted, arm brought to rest", {}});
  } else if (active_ && options_.watchdog_stops_high_level) {
    stop(reason);
    pending_events_.push_back({"watchdog", active_->info.id, reason + "; motion stopped", {}});
  } else if (active_) {
    pending_events_.push_back({"watchdog", active_->info.id, reason + "; the planned motion continues", {}});
  }
}

std::size_t MotionEngine::feed_live(Active& motion, PumpOutput& out) {
  LiveSession& live = *motion.live;
  if (SimulatedOperator* op = live.op()) {
    for (const Increment& inc : op->arrivals(last_.cycle)) {
      try {
        accept_increment(motion, inc);
        op->acknowledged(inc.seq, last_.cycle);
      } catch (const Error& e) {
        out.events.push_back({"fault", motion.info.id, e.what(), inc.seq});
      }
    }
  }
  const std::size_t fresh = motion.feeder.push_live(
      live.planner(), static_cast<std::size_t>(motion.last_index + 1), options_.live_horizon_cycles);
  done_scratch_.clear();
  live.note_reached(motion.feeder.main_start(), done_scratch_);
  for (const uint64_t seq : done_scratch_) {
    // The target is where the arm already stands and nothing has moved yet: done now (it has
    // no sample for the loop to reach). The session counts as begun.
    if (!motion.started()) {
      motion.phase = MotionPhase::approach;
      motion.observer.begin(last_.cycle);
      motion.info.status = MotionStatus::running;
    }
    increment_done(motion, seq, out);
  }
  return fresh;
}

}  // namespace telerobot::control
