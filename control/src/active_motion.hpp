#pragma once
// Private: the motion the engine runs, shared by the engine's files. Its parts have one role
// each: the feeder streams its samples into FIFO_INPUT, the observer turns measurements into
// its record, summary and progress, and a low-level motion has a live session that takes and
// plans its increments. The engine moves it through its phases.
#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "live_session.hpp"
#include "motion_observer.hpp"
#include "sample_feeder.hpp"
#include "telerobot/control/motion_engine.hpp"

namespace telerobot::control {

enum class MotionPhase {
  queued,    // opened; the loop has executed none of its samples yet
  approach,  // the loop executes the approach to the first waypoint
  motion,    // the motion proper
  settling,  // every sample executed; the arm comes to rest at the end
  settled,   // at rest at the end (a client's live session stays open a while for more)
};

struct MotionEngine::Active {
  Active(MotionInfo info_, SampleFeeder feeder_, MotionObserver observer_)
      : info(std::move(info_)), feeder(std::move(feeder_)), observer(std::move(observer_)) {}
  MotionInfo info;
  MotionPhase phase = MotionPhase::queued;
  // Why the arm is being stopped, once it is: the motion ends (stopped) when the arm is at rest.
  std::optional<std::string> stop;
  SampleFeeder feeder;
  MotionObserver observer;
  std::optional<LiveSession> live;  // a low-level motion: samples after the approach come from it
  int64_t last_index = -1;          // the last sample the loop executed
  uint64_t samples_done_cycle = 0;  // when it executed the last one (settling)
  // The motion has ended as `status`: its record is being finished, by `deadline` at the
  // latest (MotionEngine::close_motion); nothing more is fed, recorded or stopped.
  struct Ending {
    MotionStatus status;
    std::string message;
    std::chrono::steady_clock::time_point deadline;
  };
  std::optional<Ending> ending;
  // What the summary compares the motion with.
  std::vector<Vec3> waypoints;
  std::vector<double> corner_deviation;
  std::vector<int> increments;

  bool started() const noexcept { return phase != MotionPhase::queued; }
  bool main_begun() const noexcept { return phase >= MotionPhase::motion; }
  // Asks the motion to end with the arm at rest, for `reason` (the first reason is kept).
  void stop_for(const std::string& reason) {
    if (!stop) stop = reason;
  }
};

}  // namespace telerobot::control
