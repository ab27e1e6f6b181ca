#pragma once
// Computes the motion summary (API.md) from the cycles of a motion.
#include <vector>

#include "telerobot/control/types.hpp"
#include "telerobot/planner/time_scaling.hpp"

namespace telerobot::control {

// Speed from positions over a centred window of this many cycles: the encoder quantum
// (about 2 µm at the tool) would otherwise read as mm/s of noise.
inline constexpr std::size_t kSpeedWindowCycles = 20;

class SummaryAccumulator {
 public:
  // Keeps at most this many cycles (20 minutes at 1 kHz); later cycles count only in the
  // joint ratios and deadline misses.
  static constexpr std::size_t kMaxCycles = 1'200'000;

  SummaryAccumulator(double period_s, planner::JointLimits limits);

  // One control cycle of the motion proper (not the approach).
  void add(const Vec3& x_ref, const Vec3& x, const JointArray& q_ref, bool deadline_miss);
  // One control cycle of the approach: counted apart (its duration and peak speed).
  void add_approach(const Vec3& x);

  // `waypoints` are the sharp corners and leg ends; `corner_deviation` is the planner's.
  MotionSummary finish(planner::Mode mode, MotionStatus status, double planned_duration_s,
                       double path_length_m, const std::vector<Vec3>& waypoints,
                       const std::vector<double>& corner_deviation, const std::vector<int>& increments) const;

  std::size_t cycles() const noexcept { return cycles_; }
  // Forget the cycles after the first n (the arm resting after the motion ended).
  void truncate(std::size_t n);

  // The contour error of a cycle: its distance to the reference path over this many cycles
  // either side.
  static constexpr std::size_t kContourWindowCycles = 400;

 private:
  // Reference segments are grouped in blocks with a bounding sphere, so that the contour
  // search skips the blocks that cannot be nearer than the best so far (the result is exact).
  static constexpr std::size_t kBlock = 16;
  struct Sphere {
    Vec3 centre;
    double radius;
  };
  double contour_at(std::size_t k, std::size_t n) const;

  double period_s_;
  planner::JointLimits limits_;
  std::vector<Vec3> x_ref_, x_;
  // Computed as cycles come (each once its window is complete), so finish() stays short:
  // it runs under the engine's lock, at the end of a motion that may have lasted minutes.
  std::vector<double> contour_;
  std::vector<Sphere> blocks_;
  std::size_t cycles_ = 0;
  uint64_t deadline_misses_ = 0;
  JointArray q1_{}, q2_{};  // previous two q_ref
  double peak_velocity_ratio_ = 0.0;
  double peak_acceleration_ratio_ = 0.0;
  std::size_t approach_cycles_ = 0;
  double approach_peak_speed_ = 0.0;
  std::vector<Vec3> approach_window_;  // ring of the last kSpeedWindowCycles + 1 points
};

}  // namespace telerobot::control
