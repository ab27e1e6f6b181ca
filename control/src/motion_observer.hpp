#pragma once
// Private: the observer of one motion. It turns what the loop measured (FIFO_OUTPUT) into the
// motion's record (one CSV row per cycle), its summary and its progress events. The telemetry
// of every cycle, motion or none, is made by telemetry_of().
#include <cstdint>
#include <filesystem>
#include <memory>
#include <vector>

#include "telerobot/control/record.hpp"
#include "telerobot/control/summary.hpp"
#include "telerobot/control/types.hpp"
#include "telerobot/rt/types.hpp"

namespace telerobot::control {

TelemetrySample telemetry_of(const rt::Measurement& m, const Vec3& x_ref, const Vec3& x,
                             ControllerState controller);

class MotionObserver {
 public:
  MotionObserver(const std::filesystem::path& record_file, double period_s, planner::JointLimits limits,
                 uint64_t record_max_bytes = UINT64_MAX);

  // The loop executed the motion's first sample in `cycle`: the record's time zero.
  void begin(uint64_t cycle) noexcept { start_cycle_ = cycle; }
  // A cycle of the motion: a record row, and a summary cycle (of the approach, or of the motion
  // proper once `main_begun`).
  void cycle(const rt::Measurement& m, RecordPhase phase, bool main_begun, const Vec3& x_ref, const Vec3& x);
  // A cycle while the arm is being stopped: a record row only.
  void stopping_cycle(const rt::Measurement& m, const Vec3& x_ref, const Vec3& x);
  // The arm came to rest at the end: later cycles are not part of the summary.
  void settled() noexcept { settled_cycles_ = summary_.cycles(); }
  // The record's end (RecordWriter::finish and give_up): finish() closes it too, waiting up
  // to 1 s for a disk that has not taken it yet.
  bool finish_record(std::chrono::milliseconds wait) { return record_->finish(wait); }
  void give_up_record() { record_->give_up(); }
  // The summary, of the cycles up to settled() when it was called.
  MotionSummary finish(bool settled, planner::Mode mode, MotionStatus status, double planned_duration_s,
                       double path_length_m, const std::vector<Vec3>& waypoints,
                       const std::vector<double>& corner_deviation, const std::vector<int>& increments);
  // Why writing the record failed, or empty (RecordWriter::error()).
  const std::string& record_error() const noexcept { return record_->error(); }
  // The record ended because the disk did not keep up (RecordWriter::fell_behind()).
  bool record_fell_behind() const noexcept { return record_->fell_behind(); }
  // The record ended at its size limit (RecordWriter::reached_limit()).
  bool record_reached_limit() const noexcept { return record_->reached_limit(); }
  // An observer's progress event is due: at most ten a second, when the progress moved.
  bool progress_due(double progress, uint64_t cycle, double period_s) noexcept;

 private:
  double t_s(const rt::Measurement& m) const noexcept {
    return static_cast<double>(m.cycle - start_cycle_) * period_s_;
  }
  std::unique_ptr<RecordWriter> record_;
  double period_s_;
  SummaryAccumulator summary_;
  uint64_t start_cycle_ = 0;
  std::size_t settled_cycles_ = 0;
  double progress_sent_ = 0.0;
  uint64_t progress_cycle_ = 0;
};

}  // namespace telerobot::control
