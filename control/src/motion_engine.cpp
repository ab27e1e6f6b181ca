#include "telerobot/control/motion_engine.hpp"

#include "active_motion.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>

#include "telerobot/control/local_loop.hpp"
#include "telerobot/error.hpp"
#include "telerobot/planner/planners.hpp"
#include "telerobot/planner/time_scaling.hpp"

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

std::string point_text(const Vec3& p) {
  char text[80];
  std::snprintf(text, sizeof text, "(%.3f, %.3f, %.3f)", p[0], p[1], p[2]);
  return text;
}

// Which leg of the polyline `waypoints` the point `p` lies on (nearest), 1-based.
std::size_t nearest_leg(const std::vector<Vec3>& waypoints, const Vec3& p) {
  std::size_t best = 1;
  double best_d = 1e300;
  for (std::size_t i = 0; i + 1 < waypoints.size(); ++i) {
    const Vec3 a = waypoints[i], d = waypoints[i + 1] - a;
    const double t = d.squaredNorm() > 0 ? std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0, 1.0) : 0.0;
    const double dist = (a + d * t - p).norm();
    if (dist < best_d) {
      best_d = dist;
      best = i + 1;
    }
  }
  return best;
}

// Refuses a path whose points leave the safety zones. One that starts outside (an arm put
// there, or pushed there) may move back in; once inside, it must stay.
void check_path_zones(const core::SafetyZones& zones, const std::vector<Vec3>& xs, bool may_start_outside,
                      const std::function<std::string(const Vec3&)>& where) {
  if (!zones.enabled) return;
  bool inside = !may_start_outside;
  for (const Vec3& x : xs) {
    const std::string why = zones.violation(x);
    if (why.empty()) {
      inside = true;
    } else if (inside) {
      throw Error(ErrorKind::unprocessable, "safety_zone",
                  where(x) + " passes " + point_text(x) + ", " + why +
                      "; move the waypoints (GET /api/v1/robot lists the zones)");
    }
  }
}

}  // namespace

void MotionEngine::check_increment_zones(const Vec3& from, const Increment& increment) const {
  const core::SafetyZones& zones = robot_.safety;
  if (!zones.enabled) return;
  if (const std::string why = zones.violation(increment.position); !why.empty()) {
    throw Error(ErrorKind::unprocessable, "safety_zone",
                "increment " + std::to_string(increment.seq) + ": its target " +
                    point_text(increment.position) + " is " + why);
  }
  std::vector<Vec3> line;
  const double length = (increment.position - from).norm();
  const auto steps = static_cast<int>(std::ceil(length / 0.001)) + 1;
  for (int k = 0; k <= steps; ++k) line.push_back(from + (increment.position - from) * (double(k) / steps));
  check_path_zones(zones, line, true, [&](const Vec3&) {
    return "increment " + std::to_string(increment.seq) + ": the move to it";
  });
}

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

PlanResult MotionEngine::plan(const planner::MotionRequest& request, const JointArray& from) const {
  PlanResult result;
  if (request.waypoints.size() < 2) {
    throw Error(ErrorKind::invalid, "invalid_request", "a motion needs at least two waypoints");
  }
  planner::check_waypoints(kinematics_, request.waypoints);
  // An arm that stands outside the zones (pushed there, or the zones changed) may move back
  // in from where it is: its first waypoint there, and the path until it is inside.
  const Vec3 here = kinematics_.forward(from);
  const bool starts_outside = !robot_.safety.violation(here).empty();
  if (robot_.safety.enabled) {
    for (std::size_t i = 0; i < request.waypoints.size(); ++i) {
      if (i == 0 && starts_outside && (request.waypoints[0] - here).norm() < 1e-3) continue;
      if (const std::string why = robot_.safety.violation(request.waypoints[i]); !why.empty()) {
        throw Error(ErrorKind::unprocessable, "safety_zone",
                    "waypoint " + std::to_string(i + 1) + " " + point_text(request.waypoints[i]) + " is " +
                        why + "; GET /api/v1/robot lists the zones");
      }
    }
  }
  const JointArray q0 = kinematics_.inverse_or_throw(request.waypoints.front(), "waypoint 1");
  if ((kinematics_.forward(from) - request.waypoints.front()).norm() > 1e-6) {
    // At no more than the operator's speed: the approach is part of what they asked for.
    const double speed = std::min(request.velocity_m_s, options_.approach_speed_m_s);
    result.approach = planner::plan_joint_move(kinematics_, from, q0, 0.5, speed);
    if (result.approach.duration_s() > options_.bounds.max_duration_s) {
      throw Error(ErrorKind::unprocessable, "motion_too_long",
                  "the approach from where the arm is to waypoint 1 would take " +
                      std::to_string(result.approach.duration_s()) + " s at " + std::to_string(speed) +
                      " m/s; at most " + std::to_string(options_.bounds.max_duration_s) +
                      " s is allowed: raise the velocity or start closer");
    }
  }
  const planner::RequestBounds& bounds = options_.bounds;
  if (request.mode == planner::Mode::high) {
    result.motion = planner::plan_high_level(kinematics_, request, bounds.max_duration_s);
    result.path_length_m = result.motion.path_length_m;
  } else {
    const planner::Increments inc = planner::split_into_increments(request.waypoints, request.increment_m);
    result.increments = inc.per_leg;
    // The increments end to end without network waits: what the arm itself will do.
    planner::LivePlanner live(kinematics_, planner::request_limits(robot_, request), robot_.control_period_s);
    live.reset(q0);
    const bool stop_each = request.policy == planner::Policy::move_and_wait;
    for (std::size_t i = 0; i < inc.points.size(); ++i) {
      live.add(i + 1, inc.points[i], request.velocity_m_s, stop_each);
    }
    std::vector<planner::LiveSample> samples{{q0, request.waypoints.front()}};
    const auto max_samples = static_cast<std::size_t>(bounds.max_duration_s / robot_.control_period_s);
    while (live.commit(10000, samples) > 0) {
      planner::check_planning_stopped();
      if (samples.size() > max_samples) {
        throw Error(ErrorKind::unprocessable, "motion_too_long",
                    "the increments would take more than " + std::to_string(bounds.max_duration_s) +
                        " s; raise the velocity or the increment, or split the path");
      }
    }
    result.motion.period_s = robot_.control_period_s;
    for (const auto& s : samples) {
      result.motion.q.push_back(s.q);
      result.motion.x.push_back(s.x);
    }
    planner::finish(result.motion);
    for (std::size_t i = 0; i + 1 < request.waypoints.size(); ++i) {
      result.path_length_m += (request.waypoints[i + 1] - request.waypoints[i]).norm();
    }
    result.motion.path_length_m = result.path_length_m;
  }
  // The path as it will be driven, rounded corners and approach included.
  check_path_zones(robot_.safety, result.approach.x, true, [](const Vec3&) {
    return std::string("the approach from where the arm is to waypoint 1");
  });
  check_path_zones(robot_.safety, result.motion.x, starts_outside && result.approach.size() == 0,
                   [&](const Vec3& x) {
                     const std::size_t leg = nearest_leg(request.waypoints, x);
                     return "leg " + std::to_string(leg) + " (waypoint " + std::to_string(leg) + " to " +
                            std::to_string(leg + 1) + ")";
                   });
  result.planned_duration_s = result.motion.duration_s();
  return result;
}

void MotionEngine::require_can_start() const {
  if (last_.mode == rt::LoopMode::estop || last_.mode == rt::LoopMode::fault) {
    throw Error(ErrorKind::conflict, "estop_active",
                "the controller is in emergency stop or fault; POST /api/v1/reset first");
  }
  if (active_ || last_.mode == rt::LoopMode::stopping || stop_pending_) {
    throw Error(ErrorKind::conflict, "motion_running",
                "a motion is running (" + (active_ ? active_->info.id : std::string("stopping")) +
                    "); wait for it to end or stop it");
  }
}

MotionEngine::Active& MotionEngine::open_motion(planner::Mode mode, planner::Policy policy, PlanResult plan) {
  auto motion = std::make_unique<Active>(robot_.control_period_s, limits_);
  motion->info.id = history_.next_id();
  motion->info.mode = mode;
  motion->info.policy = policy;
  motion->info.status = MotionStatus::queued;
  motion->info.planned_duration_s = plan.planned_duration_s;
  motion->info.path_length_m = plan.path_length_m;
  motion->info.samples = plan.motion.size();
  motion->tag = next_tag_;
  motion->increments = plan.increments;
  motion->corner_deviation = plan.motion.corner_deviation_m;
  motion->record = std::make_unique<RecordWriter>(history_.record_file(motion->info.id));
  ++next_tag_;
  motion->info.path = path_points(plan);
  motion->samples = to_setpoints(plan.approach, motion->tag, 0);
  motion->main_start = motion->samples.size();
  if (mode == planner::Mode::high) {
    const auto main = to_setpoints(plan.motion, motion->tag, motion->main_start);
    motion->samples.insert(motion->samples.end(), main.begin(), main.end());
  }
  active_ = std::move(motion);
  pending_events_.push_back(
      {"motion_started", active_->info.id, std::string("motion started (") + to_string(mode) + ")", {}});
  return *active_;
}

MotionInfo MotionEngine::start_motion(const planner::MotionRequest& request, PlanResult plan) {
  require_can_start();
  std::vector<Vec3> corners = plan.motion.corners;
  Active& motion = open_motion(request.mode, request.policy, std::move(plan));
  motion.waypoints = request.waypoints;
  if (request.mode == planner::Mode::low) {
    motion.live = true;
    const planner::JointLimits limits = planner::request_limits(robot_, request);
    motion.live_planner.emplace(kinematics_, limits, robot_.control_period_s);
    const JointArray q0 = motion.samples.empty() ? hold_position() : motion.samples.back().q;
    motion.live_planner->reset(q0);
    const planner::Increments inc = planner::split_into_increments(request.waypoints, request.increment_m);
    motion.op = std::make_unique<SimulatedOperator>(
        request.waypoints.front(), inc.points, request.velocity_m_s, request.policy, options_.operator_rtt_s,
        robot_.control_period_s, options_.max_queued_increments);
    // The operator begins once the approach has been consumed (track()); with no approach
    // (the arm already at the first waypoint) there is nothing to consume, so it begins now.
    if (motion.main_start == 0) motion.op->begin(last_.cycle);
  }
  return motion.info;
}

void MotionEngine::stop(const std::string& reason) {
  push_command({rt::CommandType::stop, 0, 0, 0.0});
  stop_pending_ = true;
  stop_command_ = commands_pushed_;
  if (active_ && !active_->stopping) {
    active_->stopping = true;
    active_->stop_message = reason;
  }
}

void MotionEngine::estop() {
  fifos_.estop_requests.fetch_add(1, std::memory_order_release);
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
  if (active_ && !active_->stopping) {
    active_->stopping = true;
    active_->stop_message = "emergency stop";
  }
}

void MotionEngine::reset() {
  // Always sent: the loop ignores it unless in estop or fault, and the last measurement seen
  // here may predate an estop the loop has already taken.
  push_command({rt::CommandType::reset, 0, 0, 0.0});
}

void MotionEngine::finish_all(const std::string& reason, PumpOutput& out) {
  if (active_) close_motion(MotionStatus::stopped, reason, out);
  pending_events_.clear();
  release_waiters(out, true);
}

void MotionEngine::feed(Active& motion, PumpOutput& out) {
  std::size_t fresh = 0;
  while (motion.pushed < motion.samples.size() && fifos_.input.push(motion.samples[motion.pushed])) {
    ++motion.pushed;
    ++fresh;
  }
  if (motion.live && motion.pushed >= motion.samples.size() && !motion.stopping)
    fresh += feed_live(motion, out);
  if (fresh > 0)
    push_command({rt::CommandType::start, motion.tag, static_cast<uint32_t>(fresh), robot_.control_period_s});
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
  rt::Measurement m;
  while (fifos_.output.pop(m)) observe(m, out);
  if (active_) {
    feed(*active_, out);
    announce_progress(*active_, out);
  }
  if (!waiters_.empty() || !pending_taken_.empty()) release_waiters(out, false);
}

void MotionEngine::announce_progress(Active& motion, PumpOutput& out) {
  // Observers see progress too: at most ten times a second, when it moved.
  const uint64_t every = std::max<uint64_t>(1, static_cast<uint64_t>(0.1 / robot_.control_period_s));
  if (motion.info.progress <= motion.progress_sent || last_.cycle < motion.progress_cycle + every) return;
  motion.progress_sent = motion.info.progress;
  motion.progress_cycle = last_.cycle;
  Event e{"progress", motion.info.id, "", {}, motion.info.progress};
  out.events.push_back(std::move(e));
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
    if (active_ && !active_->stopping) {
      active_->stopping = true;
      active_->stop_message = zone_fault_message_;
    }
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
    if (active_ && active_->tag == m.motion_tag && !active_->stopping) {
      active_->stopping = true;
      active_->stop_message = msg;
    }
    out.events.push_back({"stopped", active_ ? std::optional(active_->info.id) : std::nullopt, msg, {}});
  }
  const Vec3 x = kinematics_.forward(m.q);
  const Vec3 x_ref = kinematics_.forward(m.q_ref);
  TelemetrySample sample;
  sample.cycle = m.cycle;
  sample.t_s = m.t_s;
  sample.q = m.q;
  sample.q_ref = m.q_ref;
  sample.x = x;
  sample.x_ref = x_ref;
  sample.controller = controller_state(m);
  out.telemetry.push_back(sample);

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
  const bool consumed =
      m.motion_tag == motion.tag &&
      ((m.mode == rt::LoopMode::track && !(m.flags & rt::kUnderrun)) || (m.flags & rt::kMotionEnd));
  if (consumed) {
    if (!motion.started) {
      motion.started = true;
      motion.start_cycle = m.cycle;
      motion.info.status = MotionStatus::running;
    }
    motion.last_index = m.index;
  }
  if (motion.stopping) {
    if (motion.started)
      motion.record->write(m, static_cast<double>(m.cycle - motion.start_cycle) * robot_.control_period_s,
                           RecordPhase::settle, x_ref, x);
    const bool at_rest = m.mode == rt::LoopMode::hold && !stop_pending_;
    if (m.mode == rt::LoopMode::estop || m.mode == rt::LoopMode::fault || at_rest) {
      if (motion.main_begun && !motion.settled) motion.settled_cycles = motion.summary.cycles();
      close_motion(m.mode == rt::LoopMode::fault ? MotionStatus::failed : MotionStatus::stopped,
                   motion.stop_message, out);
    }
    return;
  }
  if (m.mode == rt::LoopMode::fault) {
    close_motion(MotionStatus::failed, "fault: following error or joint range exceeded", out);
    return;
  }
  if (!motion.started) return;
  if (!motion.main_begun && motion.last_index >= static_cast<int64_t>(motion.main_start))
    motion.main_begun = true;
  if (motion.op && !motion.main_begun && motion.last_index + 1 >= static_cast<int64_t>(motion.main_start))
    motion.op->begin(m.cycle);

  while (!motion.done_at.empty() && motion.last_index >= static_cast<int64_t>(motion.done_at.front().first)) {
    const uint64_t seq = motion.done_at.front().second;
    motion.done_at.pop_front();
    increment_done(motion, seq, out);
  }

  const RecordPhase phase = !motion.main_begun
                                ? RecordPhase::approach
                                : (motion.samples_done ? RecordPhase::settle : RecordPhase::motion);
  motion.record->write(m, static_cast<double>(m.cycle - motion.start_cycle) * robot_.control_period_s, phase,
                       x_ref, x);
  if (m.cycle % 100 == 0) motion.record->flush();
  if (motion.main_begun) {
    motion.summary.add(x_ref, x, m.q_ref, (m.flags & rt::kDeadlineMiss) != 0);
  } else {
    motion.summary.add_approach(x);
  }

  const auto consumed_all = static_cast<std::size_t>(motion.last_index + 1) >= motion.pushed;
  const std::size_t total = motion.samples.size();
  bool done;
  double progress = 0.0;  // from what the loop executed, never from a clock
  if (!motion.live) {
    done = motion.last_index + 1 >= static_cast<int64_t>(total);
    const auto main = static_cast<double>(total - motion.main_start);
    if (motion.main_begun && main > 0.0)
      progress = static_cast<double>(motion.last_index + 1 - static_cast<int64_t>(motion.main_start)) / main;
  } else {
    const bool drained = motion.pushed >= total && consumed_all && motion.live_planner->at_rest() &&
                         !motion.tail && motion.done_at.empty();
    if (motion.op) {
      done = drained && motion.op->all_sent() && motion.main_begun;
      progress = static_cast<double>(motion.done_seq) /
                 static_cast<double>(std::max<std::size_t>(1, motion.op->total()));
    } else {
      done = drained;
    }
  }
  // 1 is kept for the end (close_motion): the last sample executed is not yet the arm settled.
  motion.info.progress = std::max(motion.info.progress, std::min(progress, kProgressBeforeDone));
  if (!done) {
    motion.samples_done = false;
    return;
  }
  if (!motion.samples_done) {
    motion.samples_done = true;
    motion.samples_done_cycle = m.cycle;
  }
  const double since = static_cast<double>(m.cycle - motion.samples_done_cycle) * robot_.control_period_s;
  if (!motion.settled &&
      ((x - x_ref).norm() < options_.settle_tolerance_m || since >= options_.settle_timeout_s)) {
    motion.settled = true;
    motion.settled_cycles = motion.summary.cycles();
  }
  if (!motion.settled) return;
  const bool live_idle = motion.live && !motion.op &&
                         static_cast<double>(m.cycle - motion.last_activity_cycle) * robot_.control_period_s <
                             options_.live_idle_close_s;
  if (!live_idle) close_motion(MotionStatus::done, "", out);
}

void MotionEngine::increment_done(Active& motion, uint64_t seq, PumpOutput& out) {
  motion.done_seq = seq;
  out.events.push_back({"increment_done", motion.info.id, "increment " + std::to_string(seq) + " done", seq});
  if (motion.op) motion.op->finished(seq, last_.cycle);
}

void MotionEngine::close_motion(MotionStatus status, const std::string& message, PumpOutput& out) {
  Active& motion = *active_;
  motion.record->close();
  motion.info.status = status;
  motion.info.message = message;
  if (status == MotionStatus::done) motion.info.progress = 1.0;
  std::vector<Vec3> corners = motion.waypoints;
  SummaryAccumulator& acc = motion.summary;
  const std::size_t keep = motion.settled || motion.stopping ? motion.settled_cycles : acc.cycles();
  acc.truncate(keep == 0 ? acc.cycles() : keep);
  motion.info.summary =
      acc.finish(motion.info.mode, status, motion.info.planned_duration_s, motion.info.path_length_m, corners,
                 motion.corner_deviation, motion.increments);
  if (motion.live && !motion.op) {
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
    s.last_increment_seq = active_->last_seq;
    s.done_increment_seq = active_->done_seq;
    if (active_->live_planner)
      s.queued_increments = active_->live_planner->queued() + active_->done_at.size();
    s.live_session = active_->live && !active_->op;
  }
  return s;
}

std::vector<MotionInfo> MotionEngine::motions() const {
  std::vector<MotionInfo> out(history_.entries().begin(), history_.entries().end());
  if (active_) out.push_back(active_->info);
  return out;
}

std::optional<MotionInfo> MotionEngine::motion(const std::string& id) const {
  if (active_ && active_->info.id == id) return active_->info;
  return history_.find(id);
}

std::optional<std::filesystem::path> MotionEngine::record_path(const std::string& id) const {
  if (!motion(id)) return std::nullopt;
  const auto path = history_.record_file(id);
  if (!std::filesystem::exists(path)) return std::nullopt;
  return path;
}

}  // namespace telerobot::control
