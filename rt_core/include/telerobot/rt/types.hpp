#pragma once
// Plain data that crosses the real-time boundary. Everything here is trivially copyable,
// fixed size and free of allocation, so it can live in the lock-free FIFOs.
#include <array>
#include <cstddef>
#include <cstdint>
#include <type_traits>

namespace telerobot::rt {

inline constexpr std::size_t kJoints = 3;
using JointArray = std::array<double, kJoints>;   // radians, rad/s or rad/s^2 as named
using CountArray = std::array<int64_t, kJoints>;  // encoder counts
using DacArray = std::array<int32_t, kJoints>;    // signed D/A codes

// The paper's FIFO_CMD message. `start` announces `sample_count` input samples of
// `motion_tag` taken every `sampling_interval_s` (must equal the control period).
enum class CommandType : uint8_t { start, stop, hold, estop, reset };
struct Command {
  CommandType type = CommandType::hold;
  uint32_t motion_tag = 0;
  uint32_t sample_count = 0;
  double sampling_interval_s = 0.0;
};

// One planned sample (FIFO_INPUT): joint reference and its feed-forward velocity.
struct Setpoint {
  JointArray q{};   // rad
  JointArray qd{};  // rad/s, velocity from this sample to the next
  uint32_t motion_tag = 0;
  uint32_t index = 0;  // position of the sample in its motion
  // CLOCK_MONOTONIC ns at which the request this sample first acts on reached the controller
  // (an increment the arm was waiting for); 0 for every other sample. For the latency figures.
  int64_t arrival_ns = 0;
};

// What the loop is doing in a cycle.
enum class LoopMode : uint8_t {
  hold = 0,      // the paper's RT5: keep the last setpoint and stabilise there
  track = 1,     // consuming input samples of a started motion
  stopping = 2,  // controlled stop: decelerating within the joint limits
  estop = 3,     // velocity commands are zero until reset
  fault = 4,     // a limit was violated in the loop; commands are zero until reset
};

// Flags in a measurement.
enum MeasurementFlag : uint32_t {
  kUnderrun = 1u << 0,      // tracking, but no input sample was ready (velocity held, or at rest)
  kMotionEnd = 1u << 1,     // this cycle consumed the last sample of the motion
  kDeadlineMiss = 1u << 2,  // the loop woke later than one period after its deadline
  kSaturated = 1u << 3,     // a velocity command hit its limit
  kLateStop = 1u << 4,      // samples came too late while moving: a controlled stop began
  kZoneStop = 1u << 5,      // the end effector left the safety zones: controlled stop, then fault
};

// One cycle of measured data (FIFO_OUTPUT).
struct Measurement {
  uint64_t cycle = 0;
  double t_s = 0.0;  // cycle * period
  JointArray q_ref{};
  JointArray qd_ref{};
  JointArray q{};  // from encoder counts, rad
  JointArray u{};  // velocity command sent through the D/A, rad/s (after quantisation)
  LoopMode mode = LoopMode::hold;
  uint32_t motion_tag = 0;
  uint32_t index = 0;  // index of the consumed sample, when tracking
  uint32_t flags = 0;
  int32_t wake_latency_ns = 0;  // 0 in lockstep
  int32_t compute_ns = 0;       // 0 in lockstep
  uint32_t skipped_periods = 0;
  uint32_t commands = 0;  // commands taken from FIFO_CMD so far: tells the producer what took effect
  uint32_t estops = 0;    // estop requests seen on the estop line so far (same purpose)
};

static_assert(std::is_trivially_copyable_v<Command>);
static_assert(std::is_trivially_copyable_v<Setpoint>);
static_assert(std::is_trivially_copyable_v<Measurement>);

}  // namespace telerobot::rt
