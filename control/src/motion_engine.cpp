#include "telerobot/control/motion_engine.hpp"

#include <algorithm>
#include <cstdio>
#include <fstream>

#include "telerobot/control/json_io.hpp"
#include "telerobot/error.hpp"
#include "telerobot/planner/planners.hpp"

namespace telerobot::control {
namespace {

constexpr double kMaxIncrementM = 0.1;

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

}  // namespace

struct MotionEngine::Active {
  Active(double period, planner::JointLimits limits) : summary(period, limits) {}
  MotionInfo info;
  uint32_t tag = 0;
  bool live = false;                  // samples after the approach come from the live planner
  std::vector<rt::Setpoint> samples;  // precomputed: approach (+ the motion in high mode)
  std::size_t main_start = 0;         // first index of the motion proper
  std::size_t pushed = 0;             // samples pushed into FIFO_INPUT
  std::optional<planner::LivePlanner> live_planner;
  std::optional<planner::LiveSample> tail;  // held back until its successor gives its velocity
  std::unique_ptr<SimulatedOperator> op;
  std::deque<std::pair<uint64_t, uint64_t>> done_at;  // (stream index, seq)
  std::vector<int> increments;
  std::vector<Vec3> waypoints;
  std::vector<double> corner_deviation;
  std::unique_ptr<RecordWriter> record;
  SummaryAccumulator summary;
  bool started = false;
  uint64_t start_cycle = 0;
  bool main_begun = false;
  int64_t last_index = -1;
  bool samples_done = false;
  uint64_t samples_done_cycle = 0;
  std::size_t settled_cycles = 0;  // summary cycles when the arm last came to rest at the end
  bool settled = false;
  uint64_t last_activity_cycle = 0;
  uint64_t last_seq = 0;
  uint64_t done_seq = 0;
  bool stopping = false;
  std::string stop_message;
  Vec3 last_target = Vec3::Zero();
};

MotionEngine::MotionEngine(const arm::RobotConfig& robot, rt::LoopFifos& fifos, EngineOptions options,
                           const JointArray& initial_q)
    : robot_(robot),
      kinematics_(robot),
      fifos_(fifos),
      options_(std::move(options)),
      limits_(planner::robot_limits(robot)) {
  last_.q = initial_q;
  last_.q_ref = initial_q;
  std::filesystem::create_directories(options_.records_dir);
  load_history();
}

MotionEngine::~MotionEngine() = default;

void MotionEngine::push_command(const rt::Command& command) {
  // The loop drains the command FIFO every period; a full FIFO means it is not running.
  if (!fifos_.command.push(command)) {
    throw Error(ErrorKind::internal, "controller_not_running", "the control loop is not taking commands");
  }
}

PlanResult MotionEngine::plan(const planner::MotionRequest& request, const JointArray& from) const {
  PlanResult result;
  if (request.waypoints.size() < 2) {
    throw Error(ErrorKind::invalid, "invalid_request", "a motion needs at least two waypoints");
  }
  planner::check_waypoints(kinematics_, request.waypoints);
  const JointArray q0 = kinematics_.inverse_or_throw(request.waypoints.front(), "waypoint 1");
  if ((kinematics_.forward(from) - request.waypoints.front()).norm() > 1e-6) {
    result.approach = planner::plan_joint_move(kinematics_, from, q0);
  }
  if (request.mode == planner::Mode::high) {
    result.motion = planner::plan_high_level(kinematics_, request);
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
    while (live.commit(100000, samples) > 0) {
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
  char id[32];
  std::snprintf(id, sizeof id, "m-%06llu", static_cast<unsigned long long>(next_id_));
  motion->info.id = id;
  motion->info.mode = mode;
  motion->info.policy = policy;
  motion->info.status = MotionStatus::queued;
  motion->info.planned_duration_s = plan.planned_duration_s;
  motion->info.path_length_m = plan.path_length_m;
  motion->info.samples = plan.motion.size();
  motion->tag = next_tag_;
  motion->increments = plan.increments;
  motion->corner_deviation = plan.motion.corner_deviation_m;
  motion->record = std::make_unique<RecordWriter>(options_.records_dir / (motion->info.id + ".csv"));
  ++next_id_;
  ++next_tag_;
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
    motion.op = std::make_unique<SimulatedOperator>(inc.points, request.velocity_m_s, request.policy,
                                                    options_.operator_rtt_s, robot_.control_period_s);
  }
  return motion.info;
}

void MotionEngine::accept_increment(Active& motion, const Increment& increment) {
  if (increment.seq <= motion.last_seq) {
    throw Error(ErrorKind::conflict, "stale_increment",
                "increment " + std::to_string(increment.seq) + " is not newer than " +
                    std::to_string(motion.last_seq) + "; seq must increase");
  }
  const Vec3 from = motion.live_planner->queued() > 0 ? motion.last_target : motion.live_planner->position();
  const double step = (increment.position - from).norm();
  if (step > kMaxIncrementM) {
    char msg[200];
    std::snprintf(msg, sizeof msg,
                  "increment %llu moves %.3f m from the previous target; at most %.3f m per increment",
                  static_cast<unsigned long long>(increment.seq), step, kMaxIncrementM);
    throw Error(ErrorKind::unprocessable, "increment_too_large", msg);
  }
  motion.live_planner->add(increment.seq, increment.position, increment.velocity_m_s,
                           increment.policy == planner::Policy::move_and_wait);
  motion.last_seq = increment.seq;
  motion.last_target = increment.position;
  motion.last_activity_cycle = last_.cycle;
  motion.settled = false;
}

IncrementAck MotionEngine::submit_increment(const Increment& increment) {
  if (last_.mode == rt::LoopMode::estop || last_.mode == rt::LoopMode::fault) {
    throw Error(ErrorKind::conflict, "estop_active",
                "the controller is in emergency stop or fault; reset first");
  }
  if (active_ && (!active_->live || active_->op)) {
    throw Error(ErrorKind::conflict, "motion_running",
                "motion " + active_->info.id + " is running; live increments are taken when it has ended");
  }
  if (active_ && active_->stopping) throw Error(ErrorKind::conflict, "motion_running", "the arm is stopping");
  if (!active_) {
    require_can_start();
    // Validate against a scratch planner first so that a refused first increment opens nothing.
    planner::LivePlanner probe(kinematics_, limits_, robot_.control_period_s);
    probe.reset(hold_position());
    probe.add(increment.seq, increment.position, increment.velocity_m_s, false);
    if ((increment.position - kinematics_.forward(hold_position())).norm() > kMaxIncrementM) {
      throw Error(ErrorKind::unprocessable, "increment_too_large",
                  "the first increment is more than 0.1 m from where the arm is");
    }
    Active& motion = open_motion(planner::Mode::low, increment.policy, PlanResult{});
    motion.live = true;
    motion.live_planner.emplace(kinematics_, limits_, robot_.control_period_s);
    motion.live_planner->reset(hold_position());
    motion.waypoints.push_back(kinematics_.forward(hold_position()));
  }
  accept_increment(*active_, increment);
  active_->waypoints.push_back(increment.position);
  return {increment.seq, active_->live_planner->queued() + active_->done_at.size()};
}

void MotionEngine::halt_live(const std::string& reason) {
  if (active_ && active_->live) {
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

void MotionEngine::stop(const std::string& reason) {
  push_command({rt::CommandType::stop, 0, 0, 0.0});
  stop_pending_ = true;
  if (active_ && !active_->stopping) {
    active_->stopping = true;
    active_->stop_message = reason;
  }
}

void MotionEngine::estop() {
  fifos_.estop_requests.fetch_add(1, std::memory_order_release);
  note_estop();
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

void MotionEngine::finish_all(const std::string& reason) {
  PumpOutput ignored;
  if (active_) close_motion(MotionStatus::stopped, reason, ignored);
  pending_events_.clear();
}

void MotionEngine::feed(Active& motion, PumpOutput& out) {
  std::size_t fresh = 0;
  while (motion.pushed < motion.samples.size() && fifos_.input.push(motion.samples[motion.pushed])) {
    ++motion.pushed;
    ++fresh;
  }
  if (motion.live && motion.pushed >= motion.samples.size() && !motion.stopping) {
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
    if (ahead < options_.live_horizon_cycles) {
      motion.live_planner->commit(options_.live_horizon_cycles - ahead, fresh_samples);
    }
    const double period = robot_.control_period_s;
    auto push_live = [&](const planner::LiveSample& s, const JointArray& qd) {
      rt::Setpoint sp;
      sp.q = s.q;
      sp.qd = qd;
      sp.motion_tag = motion.tag;
      sp.index = static_cast<uint32_t>(motion.pushed);
      if (fifos_.input.push(sp)) {
        ++motion.pushed;
        ++fresh;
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
    for (const auto& r : motion.live_planner->take_reached())
      motion.done_at.emplace_back(base + r.sample, r.seq);
  }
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
  out.events.insert(out.events.end(), pending_events_.begin(), pending_events_.end());
  pending_events_.clear();
  rt::Measurement m;
  while (fifos_.output.pop(m)) observe(m, out);
  if (active_) feed(*active_, out);
}

void MotionEngine::observe(const rt::Measurement& m, PumpOutput& out) {
  const rt::LoopMode previous = last_.mode;
  const bool first = !have_measurement_;
  last_ = m;
  have_measurement_ = true;
  if (m.flags & rt::kUnderrun) ++underruns_;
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
      out.events.push_back(
          {"estop", std::nullopt, "emergency stop: servo commands are zero; reset to continue", {}});
    if (m.mode == rt::LoopMode::fault)
      out.events.push_back({"fault",
                            std::nullopt,
                            "fault: a joint left its range or its following error limit; reset to continue",
                            {}});
    if ((previous == rt::LoopMode::estop || previous == rt::LoopMode::fault) &&
        m.mode == rt::LoopMode::hold) {
      out.events.push_back({"reset", std::nullopt, "reset: holding where the arm is", {}});
    }
  }
  if (stop_pending_ && m.mode != rt::LoopMode::stopping && previous == rt::LoopMode::stopping) {
    out.events.push_back({"stopped",
                          active_ ? std::optional(active_->info.id) : std::nullopt,
                          "stopped: the arm is at rest and holding",
                          {}});
  }
  if (stop_pending_ && m.mode != rt::LoopMode::stopping && m.mode != rt::LoopMode::track)
    stop_pending_ = false;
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
    motion.done_seq = seq;
    out.events.push_back(
        {"increment_done", motion.info.id, "increment " + std::to_string(seq) + " done", seq});
    if (motion.op) motion.op->finished(seq, m.cycle);
  }

  const RecordPhase phase = !motion.main_begun
                                ? RecordPhase::approach
                                : (motion.samples_done ? RecordPhase::settle : RecordPhase::motion);
  motion.record->write(m, static_cast<double>(m.cycle - motion.start_cycle) * robot_.control_period_s, phase,
                       x_ref, x);
  if (m.cycle % 100 == 0) motion.record->flush();
  if (motion.main_begun) motion.summary.add(x_ref, x, m.q_ref, (m.flags & rt::kDeadlineMiss) != 0);

  const auto consumed_all = static_cast<std::size_t>(motion.last_index + 1) >= motion.pushed;
  const std::size_t total = motion.samples.size();
  bool done;
  if (!motion.live) {
    done = motion.last_index + 1 >= static_cast<int64_t>(total);
    motion.info.progress =
        total > 0 ? static_cast<double>(motion.last_index + 1) / static_cast<double>(total) : 1.0;
  } else {
    const bool drained = motion.pushed >= total && consumed_all && motion.live_planner->at_rest() &&
                         !motion.tail && motion.done_at.empty();
    if (motion.op) {
      done = drained && motion.op->all_sent() && motion.main_begun;
      motion.info.progress = static_cast<double>(motion.done_seq) /
                             static_cast<double>(std::max<std::size_t>(1, motion.op->total()));
    } else {
      done = drained;
    }
  }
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
  save_info(motion.info);
  history_.push_back(motion.info);
  active_.reset();
  apply_retention();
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
  }
  return s;
}

std::vector<MotionInfo> MotionEngine::motions() const {
  std::vector<MotionInfo> out(history_.begin(), history_.end());
  if (active_) out.push_back(active_->info);
  return out;
}

std::optional<MotionInfo> MotionEngine::motion(const std::string& id) const {
  if (active_ && active_->info.id == id) return active_->info;
  for (const MotionInfo& info : history_) {
    if (info.id == id) return info;
  }
  return std::nullopt;
}

std::optional<std::filesystem::path> MotionEngine::record_path(const std::string& id) const {
  if (!motion(id)) return std::nullopt;
  const auto path = options_.records_dir / (id + ".csv");
  if (!std::filesystem::exists(path)) return std::nullopt;
  return path;
}

void MotionEngine::save_info(const MotionInfo& info) const {
  const auto path = options_.records_dir / (info.id + ".json");
  std::ofstream file(path);
  file << to_json(info).dump() << '\n';
}

void MotionEngine::load_history() {
  std::vector<std::filesystem::path> csvs;
  for (const auto& entry : std::filesystem::directory_iterator(options_.records_dir)) {
    if (entry.path().extension() == ".csv") csvs.push_back(entry.path());
  }
  std::sort(csvs.begin(), csvs.end());
  for (const auto& csv : csvs) {
    const std::string id = csv.stem().string();
    MotionInfo info;
    info.id = id;
    auto meta = csv;
    meta.replace_extension(".json");
    try {
      std::ifstream file(meta);
      if (!file) throw std::runtime_error("no metadata");
      info = motion_info_from_json(json::parse(file));
    } catch (const std::exception&) {
      // A motion the controller did not finish (killed mid-run): keep the record.
      info.status = MotionStatus::failed;
      info.message = "the controller stopped before this motion ended; its record ends there";
    }
    unsigned long long number = 0;
    if (std::sscanf(id.c_str(), "m-%llu", &number) == 1) next_id_ = std::max<uint64_t>(next_id_, number + 1);
    history_.push_back(info);
  }
  apply_retention();
}

void MotionEngine::apply_retention() {
  while (history_.size() > options_.record_retention) {
    const std::string id = history_.front().id;
    history_.pop_front();
    std::error_code ec;
    std::filesystem::remove(options_.records_dir / (id + ".csv"), ec);
    std::filesystem::remove(options_.records_dir / (id + ".json"), ec);
  }
}

}  // namespace telerobot::control
