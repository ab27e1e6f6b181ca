#include "telerobot/control/motion_engine.hpp"

#include <algorithm>
#include <cstdio>

#include "active_motion.hpp"
#include "path_checks.hpp"
#include "telerobot/control/local_loop.hpp"
#include "telerobot/error.hpp"
#include "telerobot/planner/planners.hpp"

namespace telerobot::control {
namespace {

constexpr double kProgressBeforeDone = 0.999;

std::vector<rt::Setpoint> to_setpoints(const planner::Trajectory& t, uint32_t tag, std::size_t first_index) {
  std::vector<rt::Setpoint> out(t.size());
  for (std::size_t k = 0; k < t.size(); ++k) {
    out[k].q = t.q[k];
    out[k].qd = t.qd[k];
    out[k].motion_tag = tag;
    out[k].index = static_cast<uint32_t>(first_index + k);
  }
  return out;
}

// At most MotionInfo::kPathPoints points of the approach and the motion, evenly spaced.
std::vector<Vec3> path_points(const PlanResult& plan) {
  const std::size_t n = plan.approach.size() + plan.motion.size();
  std::vector<Vec3> out;
  if (n == 0) return out;
  const std::size_t m = std::min(n, MotionInfo::kPathPoints);
  for (std::size_t j = 0; j < m; ++j) {
    const std::size_t k = m == 1 ? 0 : j * (n - 1) / (m - 1);
    out.push_back(k < plan.approach.size() ? plan.approach.x[k] : plan.motion.x[k - plan.approach.size()]);
  }
  return out;
}

}  // namespace

MotionEngine::MotionEngine(const arm::RobotConfig& robot, rt::LoopFifos& fifos, EngineOptions options,
                           const JointArray& initial_q)
    : robot_(robot),
      kinematics_(robot),
      fifos_(fifos),
      options_(std::move(options)),
      limits_(planner::robot_limits(robot)),
      history_(options_.records_dir, options_.record_retention, options_.record_retention_bytes,
               options_.motion_info_codec) {
  last_.q = initial_q;
  last_.q_ref = initial_q;
}

MotionEngine::~MotionEngine() = default;

void MotionEngine::push_command(const rt::Command& command) {
  // The loop drains the command FIFO every period; a full FIFO means it is not running.
  if (!fifos_.command.push(command)) {
    throw Error(ErrorKind::internal, "controller_not_running", "the control loop is not taking commands");
  }
  ++commands_pushed_;
}

void MotionEngine::require_can_start() const {
  if (last_.mode == rt::LoopMode::estop || last_.mode == rt::LoopMode::fault) {
    throw Error(ErrorKind::conflict, "estop_active",
                "the controller is in emergency stop or fault; POST /api/v1/reset first");
  }
  if (active_ && active_->ending) {
    throw Error(ErrorKind::conflict, "motion_running",
                "motion " + active_->info.id +
                    " has ended and its record is being written (the disk is slow); try again in a moment");
  }
  if (active_ || last_.mode == rt::LoopMode::stopping || stop_pending_) {
    throw Error(ErrorKind::conflict, "motion_running",
                "a motion is running (" + (active_ ? active_->info.id : std::string("stopping")) +
                    "); wait for it to end or stop it");
  }
}

MotionEngine::Active& MotionEngine::open_motion(planner::Mode mode, planner::Policy policy, PlanResult plan) {
  MotionInfo info;
  info.id = history_.next_id();
  info.mode = mode;
  info.policy = policy;
  info.status = MotionStatus::queued;
  info.planned_duration_s = plan.planned_duration_s;
  info.path_length_m = plan.path_length_m;
  info.samples = plan.motion.size();
  info.path = path_points(plan);
  const uint32_t tag = next_tag_++;
  std::vector<rt::Setpoint> samples = to_setpoints(plan.approach, tag, 0);
  const std::size_t main_start = samples.size();
  if (mode == planner::Mode::high) {
    const auto main = to_setpoints(plan.motion, tag, main_start);
    samples.insert(samples.end(), main.begin(), main.end());
  }
  MotionObserver observer(history_.record_file(info.id), robot_.control_period_s, limits_,
                          options_.record_max_bytes);
  active_ = std::make_unique<Active>(
      std::move(info), SampleFeeder(fifos_, tag, robot_.control_period_s, std::move(samples), main_start),
      std::move(observer));
  active_->increments = plan.increments;
  active_->corner_deviation = plan.motion.corner_deviation_m;
  pending_events_.push_back(
      {"motion_started", active_->info.id, std::string("motion started (") + to_string(mode) + ")", {}});
  return *active_;
}

MotionInfo MotionEngine::start_motion(const planner::MotionRequest& request, PlanResult plan) {
  require_can_start();
  // The increments plan() cut and checked; their samples come from the live session as the
  // operator's increments arrive (the arm moves on what has arrived, not on the plan).
  std::vector<Vec3> points = std::move(plan.increment_points);
  if (request.mode == planner::Mode::low && points.empty())
    throw Error(ErrorKind::internal, "invalid_plan", "a low-level motion starts from what plan() made of it");
  Active& motion = open_motion(request.mode, request.policy, std::move(plan));
  motion.waypoints = request.waypoints;
  if (request.mode == planner::Mode::low) {
    auto op = std::make_unique<SimulatedOperator>(
        request.waypoints.front(), std::move(points), request.velocity_m_s, request.policy,
        options_.operator_rtt_s, robot_.control_period_s, options_.max_queued_increments);
    motion.live.emplace(kinematics_, robot_.safety, planner::request_limits(robot_, request),
                        robot_.control_period_s, motion.feeder.end_of_precomputed(hold_position()),
                        std::move(op));
    // The operator begins once the approach has been consumed (track()); with no approach
    // (the arm already at the first waypoint) there is nothing to consume, so it begins now.
    if (motion.feeder.main_start() == 0) motion.live->op()->begin(last_.cycle);
  }
  return motion.info;
}

void MotionEngine::stop(const std::string& reason) {
  push_command({rt::CommandType::stop, 0, 0, 0.0});
  stop_pending_ = true;
  stop_command_ = commands_pushed_;
  if (active_) active_->stop_for(reason);
}

void MotionEngine::estop() {
  rt::raise_estop(fifos_, 0);
  note_estop();
}

void MotionEngine::when_taken(std::function<void()> done, std::chrono::steady_clock::time_point deadline) {
  Waiter w{commands_pushed_, fifos_.estop_requests.load(std::memory_order_acquire), deadline,
           std::move(done)};
  if (waiters_.size() >= kMaxWaiters) {
    // Never an unbounded list: the oldest is answered now with what is known.
    pending_taken_.push_back(std::move(waiters_.front().done));
    waiters_.erase(waiters_.begin());
  }
  waiters_.push_back(std::move(w));
}

void MotionEngine::release_waiters(PumpOutput& out, bool all) {
  const auto now = std::chrono::steady_clock::now();
  for (auto& f : pending_taken_) out.taken.push_back(std::move(f));
  pending_taken_.clear();
  std::erase_if(waiters_, [&](Waiter& w) {
    // Unsigned differences: the counters may wrap.
    const bool taken = have_measurement_ && static_cast<int32_t>(last_.commands - w.commands) >= 0 &&
                       static_cast<int32_t>(last_.estops - w.estops) >= 0;
    if (!(all || taken || now >= w.deadline)) return false;
    out.taken.push_back(std::move(w.done));
    return true;
  });
}

void MotionEngine::note_estop() {
  if (active_) active_->stop_for("emergency stop");
}

void MotionEngine::reset() {
  // Always sent: the loop ignores it unless in estop or fault, and the last measurement seen
  // here may predate an estop the loop has already taken.
  push_command({rt::CommandType::reset, 0, 0, 0.0});
}

void MotionEngine::finish_all(const std::string& reason, PumpOutput& out) {
  if (active_) close_motion(MotionStatus::stopped, reason, out);
  reap_ending(out, kRecordWait, true);  // its record: the server ends only once it is on disk, or 1 s
  pending_events_.clear();
  release_waiters(out, true);
}

void MotionEngine::feed(Active& motion, PumpOutput& out) {
  std::size_t fresh = motion.feeder.push_precomputed();
  if (motion.live && motion.feeder.precomputed_pushed() && !motion.stop) fresh += feed_live(motion, out);
  if (fresh > 0)
    push_command(
        {rt::CommandType::start, motion.feeder.tag(), static_cast<uint32_t>(fresh), robot_.control_period_s});
}

ControllerState MotionEngine::controller_state(const rt::Measurement& m) const noexcept {
  switch (m.mode) {
    case rt::LoopMode::estop:
      return ControllerState::estop;
    case rt::LoopMode::fault:
      return ControllerState::fault;
    case rt::LoopMode::stopping:
      return ControllerState::stopping;
    case rt::LoopMode::track:
      return ControllerState::running;
    case rt::LoopMode::hold:
      return active_ ? ControllerState::holding : ControllerState::idle;
  }
  return ControllerState::idle;
}

void MotionEngine::pump(PumpOutput& out) {
  // Whoever raised the estop line, the running motion ends as stopped by it.
  const uint32_t raised = fifos_.estop_requests.load(std::memory_order_acquire);
  if (raised != estops_noted_) {
    estops_noted_ = raised;
    note_estop();
  }
  out.events.insert(out.events.end(), pending_events_.begin(), pending_events_.end());
  pending_events_.clear();
  reap_ending(out, std::chrono::milliseconds(0), false);  // a motion whose record the disk now took
  rt::Measurement m;
  while (fifos_.output.pop(m)) observe(m, out);
  if (active_ && !active_->ending) {
    feed(*active_, out);
    announce_progress(*active_, out);
  }
  if (!waiters_.empty() || !pending_taken_.empty()) release_waiters(out, false);
}

void MotionEngine::announce_progress(Active& motion, PumpOutput& out) {
  // Observers see progress too: at most ten times a second, when it moved.
  if (!motion.observer.progress_due(motion.info.progress, last_.cycle, robot_.control_period_s)) return;
  out.events.push_back({"progress", motion.info.id, "", {}, motion.info.progress});
}

void MotionEngine::observe(const rt::Measurement& m, PumpOutput& out) {
  const rt::LoopMode previous = last_.mode;
  const bool first = !have_measurement_;
  last_ = m;
  have_measurement_ = true;
  if (m.flags & rt::kUnderrun) ++underruns_;
  if (m.flags & rt::kZoneStop) {
    const Vec3 x = kinematics_.forward(m.q);
    const std::string why = robot_.safety.violation(x, robot_.safety.margin_m);
    char margin[32];
    std::snprintf(margin, sizeof margin, "%.1f mm", robot_.safety.margin_m * 1000.0);
    zone_fault_message_ = std::string("fault: the end effector left the safety zones by more than ") +
                          margin + " at " + point_text(x) + (why.empty() ? "" : ", " + why) +
                          "; the arm was brought to a controlled stop. Reset, then move it back inside";
    if (active_) active_->stop_for(zone_fault_message_);
  }
  if (m.flags & rt::kLateStop) {
    ++late_sample_stops_;
    const double held_ms =
        robot_.control_period_s * 1000.0 * make_loop_config(robot_).late_sample_hold_periods;
    char msg[240];
    std::snprintf(
        msg, sizeof msg,
        "stopped: the planned samples came more than %.0f ms late (the non-real-time side stalled); "
        "the arm was brought to rest on its path within the joint limits",
        held_ms);
    if (active_ && active_->feeder.tag() == m.motion_tag) active_->stop_for(msg);
    out.events.push_back({"stopped", active_ ? std::optional(active_->info.id) : std::nullopt, msg, {}});
  }
  const Vec3 x = kinematics_.forward(m.q);
  const Vec3 x_ref = kinematics_.forward(m.q_ref);
  out.telemetry.push_back(telemetry_of(m, x_ref, x, controller_state(m)));

  if (!first && previous != m.mode) {
    if (m.mode == rt::LoopMode::estop)
      out.events.push_back({"estop",
                            active_ ? std::optional(active_->info.id) : std::nullopt,
                            "emergency stop: servo commands are zero; reset to continue",
                            {}});
    if (m.mode == rt::LoopMode::fault) {
      out.events.push_back(
          {"fault",
           std::nullopt,
           zone_fault_message_.empty()
               ? std::string("fault: a joint left its range or its following error limit; reset to continue")
               : zone_fault_message_,
           {}});
      zone_fault_message_.clear();
    }
    if ((previous == rt::LoopMode::estop || previous == rt::LoopMode::fault) &&
        m.mode == rt::LoopMode::hold) {
      out.events.push_back({"reset", std::nullopt, "reset: holding where the arm is", {}});
    }
  }
  // The stop has taken effect once the loop has taken it and is no longer decelerating.
  if (stop_pending_ && m.commands >= stop_command_ && m.mode != rt::LoopMode::stopping) {
    stop_pending_ = false;
    out.events.push_back({"stopped",
                          active_ ? std::optional(active_->info.id) : std::nullopt,
                          "stopped: the arm is at rest and holding",
                          {}});
  }
  if (active_) track(*active_, m, x_ref, x, out);
}

void MotionEngine::track(Active& motion, const rt::Measurement& m, const Vec3& x_ref, const Vec3& x,
                         PumpOutput& out) {
  if (motion.ending) return;  // over: only its record is being finished
  const bool consumed =
      m.motion_tag == motion.feeder.tag() &&
      ((m.mode == rt::LoopMode::track && !(m.flags & rt::kUnderrun)) || (m.flags & rt::kMotionEnd));
  if (consumed) {
    if (!motion.started()) {
      motion.phase = MotionPhase::approach;
      motion.observer.begin(m.cycle);
      motion.info.status = MotionStatus::running;
    }
    motion.last_index = m.index;
  }
  const auto main_start = static_cast<int64_t>(motion.feeder.main_start());
  if (motion.stop) {
    if (motion.started()) {
      motion.observer.stopping_cycle(m, x_ref, x);
      note_record_error(motion, out);
    }
    const bool at_rest = m.mode == rt::LoopMode::hold && !stop_pending_;
    if (m.mode == rt::LoopMode::estop || m.mode == rt::LoopMode::fault || at_rest) {
      if (motion.main_begun() && motion.phase != MotionPhase::settled) motion.observer.settled();
      close_motion(m.mode == rt::LoopMode::fault ? MotionStatus::failed : MotionStatus::stopped, *motion.stop,
                   out);
    }
    return;
  }
  if (m.mode == rt::LoopMode::fault) {
    close_motion(MotionStatus::failed, "fault: following error or joint range exceeded", out);
    return;
  }
  if (!motion.started()) return;
  if (motion.phase == MotionPhase::approach && motion.last_index >= main_start)
    motion.phase = MotionPhase::motion;
  if (motion.live && motion.live->op() && !motion.main_begun() && motion.last_index + 1 >= main_start)
    motion.live->op()->begin(m.cycle);

  if (motion.live) {
    done_scratch_.clear();
    motion.live->executed(motion.last_index, done_scratch_);
    for (const uint64_t seq : done_scratch_) increment_done(motion, seq, out);
  }

  const RecordPhase phase = !motion.main_begun()                    ? RecordPhase::approach
                            : motion.phase >= MotionPhase::settling ? RecordPhase::settle
                                                                    : RecordPhase::motion;
  motion.observer.cycle(m, phase, motion.main_begun(), x_ref, x);
  note_record_error(motion, out);

  const auto consumed_all = static_cast<std::size_t>(motion.last_index + 1) >= motion.feeder.pushed();
  const std::size_t total = motion.feeder.precomputed();
  bool done;
  double progress = 0.0;  // from what the loop executed, never from a clock
  if (!motion.live) {
    done = motion.last_index + 1 >= static_cast<int64_t>(total);
    const auto main = static_cast<double>(total - motion.feeder.main_start());
    if (motion.main_begun() && main > 0.0)
      progress = static_cast<double>(motion.last_index + 1 - main_start) / main;
  } else {
    const LiveSession& live = *motion.live;
    const bool drained = motion.feeder.precomputed_pushed() && consumed_all && live.planner().at_rest() &&
                         !motion.feeder.holding_tail() && live.nothing_awaiting_execution();
    if (live.op()) {
      done = drained && live.op()->all_sent() && motion.main_begun();
      progress = static_cast<double>(live.done_seq()) /
                 static_cast<double>(std::max<std::size_t>(1, live.op()->total()));
    } else {
      done = drained;
    }
  }
  // 1 is kept for the end (close_motion): the last sample executed is not yet the arm settled.
  motion.info.progress = std::max(motion.info.progress, std::min(progress, kProgressBeforeDone));
  if (!done) {
    if (motion.phase == MotionPhase::settling) motion.phase = MotionPhase::motion;
    return;
  }
  if (motion.phase < MotionPhase::settling) {
    motion.phase = MotionPhase::settling;
    motion.samples_done_cycle = m.cycle;
  }
  const double since = static_cast<double>(m.cycle - motion.samples_done_cycle) * robot_.control_period_s;
  if (motion.phase == MotionPhase::settling &&
      ((x - x_ref).norm() < options_.settle_tolerance_m || since >= options_.settle_timeout_s)) {
    motion.phase = MotionPhase::settled;
    motion.observer.settled();
  }
  if (motion.phase != MotionPhase::settled) return;
  const bool live_idle =
      motion.live && !motion.live->op() &&
      static_cast<double>(m.cycle - motion.live->last_activity_cycle()) * robot_.control_period_s <
          options_.live_idle_close_s;
  if (!live_idle) close_motion(MotionStatus::done, "", out);
}

void MotionEngine::increment_done(Active& motion, uint64_t seq, PumpOutput& out) {
  out.events.push_back({"increment_done", motion.info.id, "increment " + std::to_string(seq) + " done", seq});
  motion.live->done(seq, last_.cycle);
}

void MotionEngine::note_record_error(Active& motion, PumpOutput& out) {
  const std::string& error = motion.observer.record_error();
  if (error.empty() || !motion.info.record_error.empty()) return;
  // The motion goes on: the arm's motion does not depend on its record.
  motion.info.record_error =
      motion.observer.record_reached_limit()
          ? "the record ends early (" + error +
                "); the motion goes on, unrecorded from there. Raise records.max_record_bytes in the "
                "server's configuration for longer records, or cut the work into shorter motions"
      : motion.observer.record_fell_behind()
          ? "writing the record failed (" + error +
                "); the motion goes on. The disk of the server's data directory stalled or is too slow: "
                "check it before the next motions"
          : "writing the record failed (" + error +
                "): it ends early, up to 0.1 s before this was said; the motion goes on. "
                "Free space in the server's data directory for the records of the next motions";
  ++record_failures_;
  out.events.push_back({"record_failed", motion.info.id, motion.info.record_error, {}});
}

void MotionEngine::close_motion(MotionStatus status, const std::string& message, PumpOutput& out) {
  Active& motion = *active_;
  if (motion.ending) return;  // ended already: its record is being finished
  motion.ending = Active::Ending{status, message, std::chrono::steady_clock::now() + kRecordWait};
  reap_ending(out, options_.finish_records_later ? kRecordInlineWait : kRecordWait,
              !options_.finish_records_later);
}

void MotionEngine::reap_ending(PumpOutput& out, std::chrono::milliseconds wait, bool last_chance) {
  if (!active_ || !active_->ending) return;
  Active& motion = *active_;
  const auto now = std::chrono::steady_clock::now();
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(motion.ending->deadline - now);
  if (!motion.observer.finish_record(std::clamp(left, std::chrono::milliseconds(0), wait))) {
    // A stalled disk: the motion ends once it takes the last rows, or at the deadline.
    if (!last_chance && std::chrono::steady_clock::now() < motion.ending->deadline) return;
    motion.observer.give_up_record();
  }
  end_motion(out);
}

void MotionEngine::end_motion(PumpOutput& out) {
  Active& motion = *active_;
  const MotionStatus status = motion.ending->status;
  const std::string message = motion.ending->message;
  motion.info.status = status;
  motion.info.message = message;
  if (status == MotionStatus::done) motion.info.progress = 1.0;
  motion.info.summary = motion.observer.finish(
      motion.phase == MotionPhase::settled || motion.stop.has_value(), motion.info.mode, status,
      motion.info.planned_duration_s, motion.info.path_length_m, motion.waypoints, motion.corner_deviation,
      motion.increments);
  note_record_error(motion, out);  // the last rows are written when the record is closed
  if (motion.live && !motion.live->op()) {
    motion.info.planned_duration_s = motion.info.summary->completion_time_s;
    motion.info.summary->planned_duration_s = motion.info.summary->completion_time_s;
  }
  // Stops, estops and faults are announced when the loop reports them; only a normal end
  // needs its own event.
  if (status == MotionStatus::done) out.events.push_back({"motion_done", motion.info.id, "motion done", {}});
  motion.info.path.clear();  // only while it runs
  history_.add(motion.info);
  active_.reset();
}

StateSnapshot MotionEngine::state() const {
  StateSnapshot s;
  s.controller = controller_state(last_);
  if (stop_pending_ && s.controller == ControllerState::running) s.controller = ControllerState::stopping;
  s.q = last_.q;
  s.x = kinematics_.forward(last_.q);
  s.cycle = last_.cycle;
  if (active_) {
    s.motion_id = active_->info.id;
    if (active_->live) {
      s.last_increment_seq = active_->live->last_seq();
      s.done_increment_seq = active_->live->done_seq();
      s.queued_increments = active_->live->outstanding();
      s.live_session = !active_->live->op();
    }
  }
  return s;
}

std::vector<MotionInfo> MotionEngine::motions() const {
  std::vector<MotionInfo> out = history_.entries();
  if (active_) out.push_back(active_->info);
  return out;
}

std::optional<MotionInfo> MotionEngine::motion(const std::string& id) const {
  if (active_ && active_->info.id == id) return active_->info;
  return history_.find(id);
}

std::optional<std::filesystem::path> MotionEngine::record_path(const std::string& id) const {
  // No file operation here, under the engine's lock: the caller finds whether it is there.
  if (!motion(id)) return std::nullopt;
  return history_.record_file(id);
}

}  // namespace telerobot::control
