// Low-level supervisory control in the engine: live increments from clients and from the
// built-in remote operator, planned by the LivePlanner a short horizon ahead of the loop.
#include <cstdio>

#include "active_motion.hpp"
#include "telerobot/error.hpp"
#include "telerobot/planner/planners.hpp"

namespace telerobot::control {
namespace {
// A live increment is a small step; anything larger is a mistake, not a command.
constexpr double kMaxIncrementM = 0.1;

// Distance of the increment from `from`; throws when it is more than one increment may move.
double check_step(const Vec3& from, const Increment& increment) {
  const double step = (increment.position - from).norm();
  if (step > kMaxIncrementM) {
    char msg[200];
    std::snprintf(msg, sizeof msg,
                  "increment %llu moves %.3f m from the previous target; at most %.3f m per increment",
                  static_cast<unsigned long long>(increment.seq), step, kMaxIncrementM);
    throw Error(ErrorKind::unprocessable, "increment_too_large", msg);
  }
  return step;
}
}  // namespace

void MotionEngine::accept_increment(Active& motion, const Increment& increment, int64_t arrival_ns) {
  if (increment.seq <= motion.last_seq) {
    throw Error(ErrorKind::conflict, "stale_increment",
                "increment " + std::to_string(increment.seq) + " is not newer than " +
                    std::to_string(motion.last_seq) + "; seq must increase");
  }
  const Vec3 from = motion.live_planner->queued() > 0 ? motion.last_target : motion.live_planner->position();
  const double step = check_step(from, increment);
  check_increment_zones(from, increment);
  // The arm waits for this one: its first sample is the time from the wire to the loop.
  const bool awaited = motion.live_planner->at_rest() && !motion.tail &&
                       static_cast<std::size_t>(motion.last_index + 1) >= motion.pushed;
  motion.live_planner->add(increment.seq, increment.position, increment.velocity_m_s,
                           increment.policy == planner::Policy::move_and_wait);
  motion.last_seq = increment.seq;
  if (awaited && arrival_ns != 0) motion.awaited_arrival_ns = arrival_ns;
  if (!motion.op) {
    motion.info.path_length_m += step;
    motion.increments = {static_cast<int>(++motion.accepted)};
  }
  motion.last_target = increment.position;
  motion.last_activity_cycle = last_.cycle;
  motion.settled = false;
}

IncrementAck MotionEngine::submit_increment(const Increment& increment, int64_t arrival_ns) {
  if (last_.mode == rt::LoopMode::estop || last_.mode == rt::LoopMode::fault) {
    throw Error(ErrorKind::conflict, "estop_active",
                "the controller is in emergency stop or fault; reset first");
  }
  if (active_ && (!active_->live || active_->op)) {
    throw Error(ErrorKind::conflict, "motion_running",
                "motion " + active_->info.id + " is running; live increments are taken when it has ended");
  }
  if (active_ && active_->stopping) throw Error(ErrorKind::conflict, "motion_running", "the arm is stopping");
  if (active_ &&
      active_->live_planner->queued() + active_->done_at.size() >= options_.max_queued_increments) {
    throw Error(ErrorKind::too_many, "queue_full",
                "the controller already holds " + std::to_string(options_.max_queued_increments) +
                    " increments that have not finished; send the next one when an earlier one is done");
  }
  if (!active_) {
    require_can_start();
    // Validate against a scratch planner first so that a refused first increment opens nothing.
    check_step(kinematics_.forward(hold_position()), increment);
    check_increment_zones(kinematics_.forward(hold_position()), increment);
    planner::LivePlanner probe(kinematics_, limits_, robot_.control_period_s);
    probe.reset(hold_position());
    probe.add(increment.seq, increment.position, increment.velocity_m_s, false);
    Active& motion = open_motion(planner::Mode::low, increment.policy, PlanResult{});
    motion.live = true;
    motion.info.live = true;
    motion.live_planner.emplace(kinematics_, limits_, robot_.control_period_s);
    motion.live_planner->reset(hold_position());
    motion.waypoints.push_back(kinematics_.forward(hold_position()));
  }
  accept_increment(*active_, increment, arrival_ns);
  return {increment.seq, active_->live_planner->queued() + active_->done_at.size()};
}

void MotionEngine::halt_live(const std::string& reason) {
  if (active_ && active_->live && !active_->op) {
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
  std::size_t fresh = 0;
  if (motion.op) {
    for (const Increment& inc : motion.op->arrivals(last_.cycle)) {
      try {
        accept_increment(motion, inc);
        motion.op->acknowledged(inc.seq, last_.cycle);
      } catch (const Error& e) {
        out.events.push_back({"fault", motion.info.id, e.what(), inc.seq});
      }
    }
  }
  const auto consumed = static_cast<std::size_t>(motion.last_index + 1);
  const std::size_t ahead = motion.pushed - std::min(consumed, motion.pushed);
  std::vector<planner::LiveSample> fresh_samples;
  // Commit only what the FIFO can take now: a committed sample must never be lost.
  if (ahead < options_.live_horizon_cycles &&
      fifos_.input.write_available() > options_.live_horizon_cycles + 1) {
    motion.live_planner->commit(options_.live_horizon_cycles - ahead, fresh_samples);
  }
  const double period = robot_.control_period_s;
  auto push_live = [&](const planner::LiveSample& s, const JointArray& qd) {
    rt::Setpoint sp;
    sp.q = s.q;
    sp.qd = qd;
    sp.motion_tag = motion.tag;
    sp.index = static_cast<uint32_t>(motion.pushed);
    sp.arrival_ns = motion.awaited_arrival_ns;
    if (fifos_.input.push(sp)) {
      ++motion.pushed;
      ++fresh;
      motion.awaited_arrival_ns = 0;
    }
  };
  for (const auto& s : fresh_samples) {
    if (motion.tail) {
      JointArray qd{};
      for (std::size_t i = 0; i < 3; ++i) qd[i] = (s.q[i] - motion.tail->q[i]) / period;
      push_live(*motion.tail, qd);
    }
    motion.tail = s;
  }
  if (motion.tail && motion.live_planner->at_rest()) {
    push_live(*motion.tail, JointArray{});
    motion.tail.reset();
  }
  const uint64_t base = motion.main_start;
  for (const auto& r : motion.live_planner->take_reached()) {
    if (motion.live_planner->committed() == 0) {
      // The target is where the arm already stands and nothing has moved yet: done now
      // (it has no sample for the loop to reach). The session counts as begun.
      if (!motion.started) {
        motion.started = true;
        motion.start_cycle = last_.cycle;
        motion.info.status = MotionStatus::running;
      }
      increment_done(motion, r.seq, out);
      continue;
    }
    motion.done_at.emplace_back(base + r.sample, r.seq);
  }
  return fresh;
}

}  // namespace telerobot::control
