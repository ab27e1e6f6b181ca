#pragma once
// Non-real-time data the local controller hands to its users (the server, the simulator).
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "telerobot/planner/motion_request.hpp"
#include "telerobot/planner/trajectory.hpp"

namespace telerobot::control {

using arm::JointArray;
using arm::Vec3;

enum class ControllerState { idle, running, holding, stopping, estop, fault };
const char* to_string(ControllerState state) noexcept;

enum class MotionStatus { queued, running, done, stopped, failed };
const char* to_string(MotionStatus status) noexcept;

// One control cycle as telemetry (API.md "Stream").
struct TelemetrySample {
  uint64_t cycle = 0;
  double t_s = 0.0;
  JointArray q{};
  JointArray q_ref{};
  Vec3 x = Vec3::Zero();
  Vec3 x_ref = Vec3::Zero();
  ControllerState controller = ControllerState::idle;
};

// API.md "Motion summary". Figures cover the motion proper, not the approach move.
struct MotionSummary {
  planner::Mode mode = planner::Mode::high;
  MotionStatus status = MotionStatus::done;
  double completion_time_s = 0.0;
  double planned_duration_s = 0.0;
  double path_length_m = 0.0;
  double max_tracking_error_m = 0.0;
  double rms_tracking_error_m = 0.0;
  double max_contour_error_m = 0.0;
  double max_corner_deviation_m = 0.0;
  double peak_speed_m_s = 0.0;
  double peak_joint_velocity_ratio = 0.0;
  double peak_joint_acceleration_ratio = 0.0;
  uint64_t samples = 0;  // control cycles of the motion
  uint64_t deadline_misses = 0;
  std::vector<int> increments;           // per leg, low mode only
  int stops = 0;                         // times the arm came to rest inside a leg (low mode)
  double wait_time_s = 0.0;              // time spent holding between increments (low mode)
  double distance_m = 0.0;               // the measured tool path of the motion (a stopped one's is shorter)
  double approach_duration_s = 0.0;      // the approach to waypoint 1 before the motion (not counted above)
  double approach_peak_speed_m_s = 0.0;  // its peak measured speed (same window as peak_speed_m_s)
};

struct MotionInfo {
  std::string id;
  planner::Mode mode = planner::Mode::high;
  planner::Policy policy = planner::Policy::move_and_wait;
  MotionStatus status = MotionStatus::queued;
  bool live = false;    // a live session of a client's increments (jogging), not a request
  std::string message;  // why it stopped or failed
  // Why its record ends early (writing it failed: the disk full), or empty. The motion
  // itself goes on.
  std::string record_error;
  double planned_duration_s = 0.0;
  double path_length_m = 0.0;
  uint64_t samples = 0;
  // 0..1: the share of the motion's samples the loop has executed (low mode from a request:
  // of its increments done); monotonic, and 1 only once the motion is done.
  double progress = 0.0;
  std::optional<MotionSummary> summary;  // once it has ended
  // While it runs: where it goes (approach and motion, at most kPathPoints points of the
  // planned tool path; low mode from a request: the increments' targets), for every viewer.
  std::vector<Vec3> path;
  static constexpr std::size_t kPathPoints = 256;
};

// What POST /api/v1/plans answers.
struct PlanResult {
  planner::Trajectory approach;  // from where the arm is to the first waypoint (may be empty)
  planner::Trajectory motion;    // the motion proper (high mode; low mode: the increments end to end)
  double planned_duration_s = 0.0;
  double path_length_m = 0.0;
  std::vector<int> increments;  // low mode: count per leg
  // Low mode: the increments' positions, cut once here; the built-in operator sends these.
  std::vector<Vec3> increment_points;
};

struct Increment {
  uint64_t seq = 0;
  Vec3 position = Vec3::Zero();
  double velocity_m_s = 0.02;
  planner::Policy policy = planner::Policy::blend;
};

struct IncrementAck {
  uint64_t seq = 0;
  std::size_t queued = 0;  // increments received and not finished
};

struct StateSnapshot {
  ControllerState controller = ControllerState::idle;
  JointArray q{};
  Vec3 x = Vec3::Zero();
  std::optional<std::string> motion_id;
  uint64_t cycle = 0;
  uint64_t last_increment_seq = 0;  // highest seq received
  uint64_t done_increment_seq = 0;  // highest seq whose motion has finished
  std::size_t queued_increments = 0;
  // The running motion takes live increments from clients (the watchdog's business); a
  // low-level motion started with a request runs its increments itself, like a planned one.
  bool live_session = false;
};

struct Event {
  std::string event;  // motion_started, motion_done, stopped, estop, fault, watchdog, increment_done, reset,
                      // progress, record_failed
  std::optional<std::string> motion_id;
  std::string message;
  std::optional<uint64_t> seq;     // increment_done
  std::optional<double> progress;  // progress: the running motion's MotionInfo::progress
};

struct Percentiles {
  double p50 = 0.0, p99 = 0.0, p999 = 0.0, max = 0.0;
};

struct LoopMetrics {
  double period_s = 0.001;
  uint64_t cycles = 0;
  uint64_t deadline_misses = 0;
  uint64_t skipped_periods = 0;
  uint64_t underruns = 0;
  uint64_t late_sample_stops = 0;
  uint64_t record_failures = 0;        // motions whose record could not be written to its end
  uint64_t summaries_waiting = 0;      // motions' summaries (and removals) waiting for the disk
  double summaries_oldest_wait_s = 0;  // how long the oldest of them has waited
  uint64_t plant_warnings = 0;         // MuJoCo's warnings (simulated arm), counted, never printed
  uint64_t plant_errors = 0;
  bool realtime_scheduling = false;  // SCHED_FIFO and mlockall took effect
  Percentiles wake_latency_us;       // over the recent window
  Percentiles compute_us;
  // From a request's arrival at the controller to its D/A command (an increment the arm was
  // waiting for: the end of the cycle that executed its first sample; an estop: its zero codes,
  // between cycles or by the cycle that took it), since start.
  Percentiles increment_to_cycle_us;
  Percentiles estop_to_cycle_us;
  uint64_t increment_to_cycle_samples = 0;
  uint64_t estop_to_cycle_samples = 0;
  uint64_t estops_between_cycles = 0;  // acted on while the loop slept, not at its next period
};

}  // namespace telerobot::control
