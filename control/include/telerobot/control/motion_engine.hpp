#pragma once
// The non-real-time side of the local controller (the paper's NRT and L processes): it
// plans (motion_planning.cpp), streams samples into FIFO_INPUT with start commands (the
// motion's SampleFeeder), reads FIFO_OUTPUT into the records, the summaries and the
// telemetry (its MotionObserver), takes live increments (its LiveSession), and moves every
// motion through its phases (MotionPhase) to its end.
// Single-threaded: the owner serialises all calls (the wall-clock Controller with a mutex,
// lockstep runs by construction). pump() is the only place data crosses the boundary.
#include <chrono>
#include <deque>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "telerobot/arm/kinematics.hpp"
#include "telerobot/control/motion_history.hpp"
#include "telerobot/control/record.hpp"
#include "telerobot/control/simulated_operator.hpp"
#include "telerobot/control/summary.hpp"
#include "telerobot/control/types.hpp"
#include "telerobot/planner/live_planner.hpp"
#include "telerobot/rt/fifo.hpp"

namespace telerobot::control {

struct EngineOptions {
  std::filesystem::path records_dir = "data/records";
  std::size_t record_retention = 200;
  uint64_t record_retention_bytes = 2ull << 30;  // records kept, newest first, up to this size
  uint64_t record_max_bytes = 1ull << 30;        // one record's largest size: it ends there
  std::size_t max_queued_increments = 256;       // live increments waiting; more: 429 queue_full
  planner::RequestBounds bounds;                 // what one request may ask
  double approach_speed_m_s = 1e9;               // the approach moves at min(this, the motion's velocity)
  bool watchdog_stops_high_level = false;
  double operator_rtt_s = 0.0;           // round trip of the built-in low-level operator
  std::size_t live_horizon_cycles = 60;  // live samples committed ahead of the loop
  double live_idle_close_s = 2.0;        // a live session ends after this long at rest
  double settle_tolerance_m = 5e-5;      // motion complete once within this of its end
  double settle_timeout_s = 0.5;
  MotionInfoCodec motion_info_codec;  // summaries' file form; none: not persisted (motion_history.hpp)
  // A motion's record that its disk has not finished within kRecordInlineWait of the motion's
  // end is waited for by later pump() rounds, not by the caller (who holds the engine's lock):
  // the real-time Controller. Off, close_motion waits for it (lockstep runs, in step).
  bool finish_records_later = false;
};

struct PumpOutput {
  std::vector<TelemetrySample> telemetry;
  std::vector<Event> events;
  std::vector<std::function<void()>> taken;  // when_taken() callbacks now due
};

class MotionEngine {
 public:
  MotionEngine(const arm::RobotConfig& robot, rt::LoopFifos& fifos, EngineOptions options,
               const JointArray& initial_q);
  ~MotionEngine();

  const arm::Kinematics& kinematics() const noexcept { return kinematics_; }
  const planner::RequestBounds& bounds() const noexcept { return options_.bounds; }
  // Where a new motion starts: the loop's hold setpoint.
  JointArray hold_position() const noexcept { return last_.q_ref; }

  // Plans from `from` without changing anything. Thread safe (const, no shared state).
  PlanResult plan(const planner::MotionRequest& request, const JointArray& from) const;
  // Starts a motion planned by plan() from hold_position(). Throws Error(conflict).
  MotionInfo start_motion(const planner::MotionRequest& request, PlanResult plan);
  // `arrival_ns`: when it reached the controller (CLOCK_MONOTONIC), carried by the first sample
  // that acts on it when the arm was waiting for it (the latency figures); 0: not timed.
  IncrementAck submit_increment(const Increment& increment, int64_t arrival_ns = 0);
  void halt_live(const std::string& reason);
  void stop(const std::string& reason = "stop requested");
  // Raises the estop line; pump() notices a line raised by anyone (the Controller raises it
  // without the engine's lock).
  void estop();
  void reset();
  // `done` goes into PumpOutput::taken once the loop has taken every command and estop
  // issued so far, or at `deadline`. At most kMaxWaiters wait; more are due at once.
  void when_taken(std::function<void()> done, std::chrono::steady_clock::time_point deadline);
  static constexpr std::size_t kMaxWaiters = 1024;
  // Brings everything to an end (shutdown): stops motions, closes their records, releases
  // every when_taken() waiter into `out`.
  void finish_all(const std::string& reason, PumpOutput& out);

  void pump(PumpOutput& out);

  StateSnapshot state() const;
  bool busy() const noexcept { return active_ != nullptr; }
  // A motion's end waits this long for its record's last rows under the caller's lock, and
  // this long in all (then the record's error says the disk stalled).
  static constexpr std::chrono::milliseconds kRecordInlineWait{20};
  static constexpr std::chrono::milliseconds kRecordWait = RecordWriter::kCloseWait;  // as its error says
  std::vector<MotionInfo> motions() const;
  std::optional<MotionInfo> motion(const std::string& id) const;
  std::optional<std::filesystem::path> record_path(const std::string& id) const;
  // Waits until the summaries of the motions that have ended are on disk and the retention
  // is applied (MotionHistory::settle): for lockstep runs, which do everything in step.
  bool settle_history(std::chrono::milliseconds timeout) const { return history_.settle(timeout); }
  MotionHistory::Backlog history_backlog() const { return history_.backlog(); }
  uint64_t underruns() const noexcept { return underruns_; }
  // Motions the loop ended in a controlled stop because their samples came too late.
  uint64_t late_sample_stops() const noexcept { return late_sample_stops_; }
  uint64_t record_failures() const noexcept { return record_failures_; }

 private:
  struct Active;
  void require_can_start() const;
  Active& open_motion(planner::Mode mode, planner::Policy policy, PlanResult plan);
  void feed(Active& motion, PumpOutput& out);
  std::size_t feed_live(Active& motion, PumpOutput& out);
  void observe(const rt::Measurement& m, PumpOutput& out);
  void track(Active& motion, const rt::Measurement& m, const Vec3& x_ref, const Vec3& x, PumpOutput& out);
  // The motion is over: its record is finished, then it ends (end_motion) as `status`. A
  // record the disk has not taken within kRecordInlineWait is left to finish while the engine
  // goes on (the real-time Controller: EngineOptions::finish_records_later); reap_ending()
  // ends the motion once it has, or after kRecordWait with the record's error (at
  // once should `last_chance` be true and the record not finished within `wait`).
  void close_motion(MotionStatus status, const std::string& message, PumpOutput& out);
  void reap_ending(PumpOutput& out, std::chrono::milliseconds wait, bool last_chance);
  void end_motion(PumpOutput& out);
  void increment_done(Active& motion, uint64_t seq, PumpOutput& out);
  // Once writing the motion's record failed: said in its info and in a "record_failed" event.
  void note_record_error(Active& motion, PumpOutput& out);
  // True when the arm was at rest waiting for it.
  bool accept_increment(Active& motion, const Increment& increment, int64_t arrival_ns = 0);
  ControllerState controller_state(const rt::Measurement& m) const noexcept;
  void push_command(const rt::Command& command);
  void note_estop();
  void release_waiters(PumpOutput& out, bool all);
  void announce_progress(Active& motion, PumpOutput& out);

  arm::RobotConfig robot_;
  arm::Kinematics kinematics_;
  rt::LoopFifos& fifos_;
  EngineOptions options_;
  planner::JointLimits limits_;
  rt::Measurement last_{};
  bool have_measurement_ = false;
  uint32_t next_tag_ = 1;
  std::unique_ptr<Active> active_;
  MotionHistory history_;
  std::vector<Event> pending_events_;
  uint64_t underruns_ = 0;
  uint64_t late_sample_stops_ = 0;
  uint64_t record_failures_ = 0;
  std::string zone_fault_message_;  // set when the loop reports a safety-zone stop
  bool stop_pending_ = false;
  uint32_t commands_pushed_ = 0;  // compared with Measurement::commands
  uint32_t stop_command_ = 0;     // commands_pushed_ once the last stop was pushed
  uint32_t estops_noted_ = 0;     // the estop line's count when pump() last looked
  struct Waiter {
    uint32_t commands, estops;
    std::chrono::steady_clock::time_point deadline;
    std::function<void()> done;
  };
  std::vector<Waiter> waiters_;
  std::vector<std::function<void()>> pending_taken_;  // due at the next pump
  std::vector<uint64_t> done_scratch_;                // increments done in this cycle (reused)
};

}  // namespace telerobot::control
