#include "motion_observer.hpp"

#include <algorithm>

namespace telerobot::control {

TelemetrySample telemetry_of(const rt::Measurement& m, const Vec3& x_ref, const Vec3& x,
                             ControllerState controller) {
  TelemetrySample sample;
  sample.cycle = m.cycle;
  sample.t_s = m.t_s;
  sample.q = m.q;
  sample.q_ref = m.q_ref;
  sample.x = x;
  sample.x_ref = x_ref;
  sample.controller = controller;
  return sample;
}

MotionObserver::MotionObserver(const std::filesystem::path& record_file, double period_s,
                               planner::JointLimits limits, uint64_t record_max_bytes)
    : record_(std::make_unique<RecordWriter>(record_file, RecordWriter::kDefaultQueueRows, record_max_bytes)),
      period_s_(period_s),
      summary_(period_s, limits) {}

void MotionObserver::cycle(const rt::Measurement& m, RecordPhase phase, bool main_begun, const Vec3& x_ref,
                           const Vec3& x) {
  record_->write(m, t_s(m), phase, x_ref, x);
  if (m.cycle % 100 == 0) record_->flush();
  if (main_begun) {
    summary_.add(x_ref, x, m.q_ref, (m.flags & rt::kDeadlineMiss) != 0);
  } else {
    summary_.add_approach(x);
  }
}

void MotionObserver::stopping_cycle(const rt::Measurement& m, const Vec3& x_ref, const Vec3& x) {
  record_->write(m, t_s(m), RecordPhase::settle, x_ref, x);
}

MotionSummary MotionObserver::finish(bool settled, planner::Mode mode, MotionStatus status,
                                     double planned_duration_s, double path_length_m,
                                     const std::vector<Vec3>& waypoints,
                                     const std::vector<double>& corner_deviation,
                                     const std::vector<int>& increments) {
  record_->close();
  const std::size_t keep = settled ? settled_cycles_ : summary_.cycles();
  summary_.truncate(keep == 0 ? summary_.cycles() : keep);
  return summary_.finish(mode, status, planned_duration_s, path_length_m, waypoints, corner_deviation,
                         increments);
}

bool MotionObserver::progress_due(double progress, uint64_t cycle, double period_s) noexcept {
  const uint64_t every = std::max<uint64_t>(1, static_cast<uint64_t>(0.1 / period_s));
  if (progress <= progress_sent_ || cycle < progress_cycle_ + every) return false;
  progress_sent_ = progress;
  progress_cycle_ = cycle;
  return true;
}

}  // namespace telerobot::control
