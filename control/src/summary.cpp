#include "telerobot/control/summary.hpp"

#include <algorithm>
#include <cmath>

namespace telerobot::control {
namespace {

double distance_to_segment(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}

// Grows a per-cycle vector by doubling, but never past the cap: past 2^20 cycles plain doubling
// would reserve 2^21 for a cap of 1.2 M, 40 % more memory than it can ever use.
template <typename T>
void reserve_for_one_more(std::vector<T>& v, std::size_t cap) {
  if (v.size() < v.capacity()) return;
  v.reserve(std::min(cap, std::max<std::size_t>(1024, 2 * v.capacity())));
}

}  // namespace

SummaryAccumulator::SummaryAccumulator(double period_s, planner::JointLimits limits)
    : period_s_(period_s), limits_(limits) {}

void SummaryAccumulator::add(const Vec3& x_ref, const Vec3& x, const JointArray& q_ref, bool deadline_miss) {
  if (cycles_ < kMaxCycles) {
    reserve_for_one_more(x_ref_, kMaxCycles);
    reserve_for_one_more(x_, kMaxCycles);
    x_ref_.push_back(x_ref);
    x_.push_back(x);
    const std::size_t n = x_ref_.size();
    if (n % kBlock == 1 && n > kBlock) {  // the block of segments ending at this point is complete
      const std::size_t first = n - 1 - kBlock;
      Vec3 lo = x_ref_[first], hi = x_ref_[first];
      for (std::size_t j = first; j < n; ++j) {
        lo = lo.cwiseMin(x_ref_[j]);
        hi = hi.cwiseMax(x_ref_[j]);
      }
      const Vec3 centre = 0.5 * (lo + hi);
      double radius = 0.0;
      for (std::size_t j = first; j < n; ++j) radius = std::max(radius, (x_ref_[j] - centre).norm());
      blocks_.push_back({centre, radius});
    }
    while (contour_.size() + kContourWindowCycles < n) {
      reserve_for_one_more(contour_, kMaxCycles);
      contour_.push_back(contour_at(contour_.size(), n));
    }
  }
  if (deadline_miss) ++deadline_misses_;
  if (cycles_ >= 1) {
    for (std::size_t i = 0; i < 3; ++i) {
      const double v = std::abs(q_ref[i] - q1_[i]) / period_s_;
      peak_velocity_ratio_ = std::max(peak_velocity_ratio_, v / limits_.max_velocity[i]);
      if (cycles_ >= 2) {
        const double a = std::abs(q_ref[i] - 2.0 * q1_[i] + q2_[i]) / (period_s_ * period_s_);
        peak_acceleration_ratio_ = std::max(peak_acceleration_ratio_, a / limits_.max_acceleration[i]);
      }
    }
  }
  q2_ = q1_;
  q1_ = q_ref;
  ++cycles_;
}

void SummaryAccumulator::add_approach(const Vec3& x) {
  const std::size_t w = kSpeedWindowCycles;
  if (approach_window_.size() < w + 1) {
    approach_window_.push_back(x);
  } else {
    approach_window_[approach_cycles_ % (w + 1)] = x;
  }
  ++approach_cycles_;
  if (approach_cycles_ > w) {
    // The oldest and the newest of the ring: w cycles apart.
    const Vec3& newest = approach_window_[(approach_cycles_ - 1) % (w + 1)];
    const Vec3& oldest = approach_window_[approach_cycles_ % (w + 1)];
    approach_peak_speed_ =
        std::max(approach_peak_speed_, (newest - oldest).norm() / (static_cast<double>(w) * period_s_));
  }
}

double SummaryAccumulator::contour_at(std::size_t k, std::size_t n) const {
  const double e = (x_[k] - x_ref_[k]).norm();
  double contour = e;
  const std::size_t lo = k > kContourWindowCycles ? k - kContourWindowCycles : 0;
  const std::size_t hi = std::min(n - 1, k + kContourWindowCycles);
  for (std::size_t j = lo; j < hi;) {
    const std::size_t b = j / kBlock;
    if (j % kBlock == 0 && j + kBlock <= hi && b < blocks_.size()) {
      // Every point of the block's segments is within the sphere: none is nearer than this.
      const double bound = (x_[k] - blocks_[b].centre).norm() - blocks_[b].radius - 1e-9;
      if (bound < contour) {
        for (std::size_t i = j; i < j + kBlock; ++i)
          contour = std::min(contour, distance_to_segment(x_[k], x_ref_[i], x_ref_[i + 1]));
      }
      j += kBlock;
      continue;
    }
    contour = std::min(contour, distance_to_segment(x_[k], x_ref_[j], x_ref_[j + 1]));
    ++j;
  }
  return contour;
}

void SummaryAccumulator::truncate(std::size_t n) {
  if (n >= cycles_) return;
  cycles_ = n;
  if (x_.size() > n) {
    x_.resize(n);
    x_ref_.resize(n);
    // Kept: the contours and blocks that use no point past n (finish() redoes the rest).
    contour_.resize(std::min(contour_.size(), n > kContourWindowCycles ? n - 1 - kContourWindowCycles : 0));
    blocks_.resize(std::min(blocks_.size(), n > 0 ? (n - 1) / kBlock : 0));
  }
}

MotionSummary SummaryAccumulator::finish(planner::Mode mode, MotionStatus status, double planned_duration_s,
                                         double path_length_m, const std::vector<Vec3>& waypoints,
                                         const std::vector<double>& corner_deviation,
                                         const std::vector<int>& increments) const {
  MotionSummary s;
  s.mode = mode;
  s.status = status;
  s.planned_duration_s = planned_duration_s;
  s.path_length_m = path_length_m;
  s.samples = cycles_;
  s.completion_time_s = static_cast<double>(cycles_) * period_s_;
  s.deadline_misses = deadline_misses_;
  s.peak_joint_velocity_ratio = peak_velocity_ratio_;
  s.peak_joint_acceleration_ratio = peak_acceleration_ratio_;
  s.increments = increments;
  s.approach_duration_s = static_cast<double>(approach_cycles_) * period_s_;
  s.approach_peak_speed_m_s = approach_peak_speed_;
  for (double d : corner_deviation) s.max_corner_deviation_m = std::max(s.max_corner_deviation_m, d);

  const std::size_t n = x_.size();
  double sum2 = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    const double e = (x_[k] - x_ref_[k]).norm();
    s.max_tracking_error_m = std::max(s.max_tracking_error_m, e);
    sum2 += e * e;
    // Computed in add() once the window was complete; the last cycles' windows end at n.
    const double contour = k < contour_.size() ? contour_[k] : contour_at(k, n);
    s.max_contour_error_m = std::max(s.max_contour_error_m, contour);
  }
  s.rms_tracking_error_m = n > 0 ? std::sqrt(sum2 / static_cast<double>(n)) : 0.0;
  // Measured distance: over the speed window, so encoder quantisation does not add up.
  for (std::size_t k = kSpeedWindowCycles; k < n; k += kSpeedWindowCycles)
    s.distance_m += (x_[k] - x_[k - kSpeedWindowCycles]).norm();
  if (n > 1) s.distance_m += (x_[n - 1] - x_[(n - 1) / kSpeedWindowCycles * kSpeedWindowCycles]).norm();

  const std::size_t w = kSpeedWindowCycles, half = w / 2;
  for (std::size_t k = half; k + half < n; ++k) {
    const double v = (x_[k + half] - x_[k - half]).norm() / (static_cast<double>(w) * period_s_);
    s.peak_speed_m_s = std::max(s.peak_speed_m_s, v);
  }

  // Rests of the reference inside the motion, away from the waypoints: the move-and-wait
  // stops. The reference counts as at rest below a tenth of its peak speed (an instant at
  // zero speed still moves ~1 µm in the cycles around it) and moving again above a fifth.
  double peak_ref = 0.0;
  for (std::size_t k = 1; k < n; ++k) peak_ref = std::max(peak_ref, (x_ref_[k] - x_ref_[k - 1]).norm());
  bool resting = false, moved = false;
  std::size_t rest_start = 0;
  for (std::size_t k = 1; k < n && peak_ref > 0.0; ++k) {
    const double step = (x_ref_[k] - x_ref_[k - 1]).norm();
    if (!resting && moved && step < 0.1 * peak_ref) {
      resting = true;
      rest_start = k;
    } else if (resting && step > 0.2 * peak_ref) {
      resting = false;
      s.wait_time_s += static_cast<double>(k - rest_start) * period_s_;
      bool at_waypoint = false;
      for (const Vec3& wp : waypoints) at_waypoint = at_waypoint || (x_ref_[rest_start] - wp).norm() < 1e-4;
      if (!at_waypoint) ++s.stops;
    }
    moved = moved || step > 0.2 * peak_ref;
  }
  return s;
}

}  // namespace telerobot::control
