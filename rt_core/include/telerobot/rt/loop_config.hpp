#pragma once
// Everything the control loop needs to know about the arm, in plain numbers. Built from the
// robot config on the non-real-time side; rt_core itself reads no files.
#include <array>

#include "telerobot/rt/types.hpp"

namespace telerobot::rt {

// The Cartesian safety zones as the loop checks them every period: plain numbers and a
// forward-kinematics function (real-time safe, supplied by the arm's side).
struct ZoneGuard {
  bool enabled = false;
  std::array<double, 3> workspace_min{}, workspace_max{};
  struct Box {
    std::array<double, 3> min{}, max{};
  };
  std::array<Box, 8> keep_out{};
  uint32_t keep_out_count = 0;
  double margin_m = 0.01;  // the measured point may stray this far before the loop acts
  void (*forward)(const void* context, const JointArray& q, std::array<double, 3>& x) noexcept = nullptr;
  const void* context = nullptr;
};

struct LoopConfig {
  double period_s = 0.001;
  int64_t encoder_counts_per_rev = 819200;
  int dac_bits = 16;
  double dac_full_scale_rad_s = 2.0;
  JointArray kp_per_s{};   // position loop, proportional
  JointArray ki_per_s2{};  // position loop, integral
  double integral_limit_rad_s = 0.3;
  JointArray acceleration_feedforward_s{};  // velocity lead per unit reference acceleration
  JointArray q_min{};                       // rad
  JointArray q_max{};                       // rad
  JointArray max_velocity{};                // rad/s
  JointArray max_acceleration{};            // rad/s^2
  // Velocity commands may exceed the planning limit by this factor so that the loop can
  // correct errors while tracking a reference that runs at the limit.
  double command_velocity_margin = 1.2;
  // A joint error beyond this faults the loop (commands zero, like an estop).
  double following_error_limit_rad = 0.05;
  // Joint range overrun tolerated before faulting.
  double range_margin_rad = 0.02;
  // A late input sample while moving: the loop holds the reference velocity (the reference
  // goes on along its tangent) for up to this many periods, then drops the samples whose
  // time it spent so as to stay on the plan's time line. Short enough that the position the
  // hold reaches differs from the plan's by well under what one period of acceleration
  // changes (kp * a (H T)^2 / 2 < a T: H <= sqrt(2 / (kp T)), 4 at 1 kHz with kp 100/s).
  // Samples later than that: the motion ends in a controlled stop on its path, within the
  // joint accelerations (counted: late_sample_stops).
  uint32_t late_sample_hold_periods = 4;
  // The measured end effector leaves the safety zones by more than their margin: controlled
  // stop, then fault (reset, then move it back inside). Armed once the point is inside.
  ZoneGuard zones{};
};

}  // namespace telerobot::rt
