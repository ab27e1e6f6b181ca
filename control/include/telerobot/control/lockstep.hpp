#pragma once
// Lockstep runs: the planner, the real-time core and the plant in one thread, the plant
// stepped exactly one period per control cycle, as fast as the CPU allows. The same
// request always gives the same record, byte for byte.
#include <functional>

#include "telerobot/control/local_loop.hpp"
#include "telerobot/control/motion_engine.hpp"

namespace telerobot::control {

class LockstepSystem {
 public:
  LockstepSystem(const arm::RobotConfig& robot, EngineOptions options, const arm::JointArray& q0);

  // One cycle: the non-real-time pump, then the control loop. `out` collects telemetry and
  // events when given.
  void step(PumpOutput* out = nullptr);
  // Plans and runs a motion to its end (or `max_s` of simulated time). Throws Error when
  // the request is refused.
  MotionInfo run(const planner::MotionRequest& request, double max_s = 600.0,
                 const std::function<void(const PumpOutput&)>& observer = {});

  MotionEngine& engine() noexcept { return engine_; }
  rt::ControlLoop& loop() noexcept { return local_.loop; }
  plant::SimulatedArm& arm() noexcept { return local_.arm; }
  rt::LoopFifos& fifos() noexcept { return *local_.fifos; }
  double period_s() const noexcept { return period_s_; }

 private:
  LocalLoop local_;
  MotionEngine engine_;
  double period_s_;
};

}  // namespace telerobot::control
