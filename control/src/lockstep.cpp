#include "telerobot/control/lockstep.hpp"

#include "telerobot/error.hpp"

namespace telerobot::control {

LockstepSystem::LockstepSystem(const arm::RobotConfig& robot, EngineOptions options,
                               const arm::JointArray& q0)
    : local_(robot, q0),
      engine_(robot, *local_.fifos, std::move(options), local_.loop.setpoint()),
      period_s_(robot.control_period_s) {}

void LockstepSystem::step(PumpOutput* out) {
  PumpOutput scratch;
  engine_.pump(out != nullptr ? *out : scratch);
  local_.loop.cycle(rt::CycleTiming{});
}

MotionInfo LockstepSystem::run(const planner::MotionRequest& request, double max_s,
                               const std::function<void(const PumpOutput&)>& observer) {
  step();  // let the engine see where the loop holds
  PlanResult plan = engine_.plan(request, engine_.hold_position());
  const MotionInfo started = engine_.start_motion(request, std::move(plan));
  const auto max_cycles = static_cast<uint64_t>(max_s / period_s_);
  PumpOutput out;
  for (uint64_t k = 0; k < max_cycles && engine_.busy(); ++k) {
    out.telemetry.clear();
    out.events.clear();
    step(&out);
    if (observer) observer(out);
  }
  if (engine_.busy()) engine_.finish_all("timed out in lockstep", out);
  return *engine_.motion(started.id);
}

}  // namespace telerobot::control
