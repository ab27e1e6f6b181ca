#include "telerobot/control/lockstep.hpp"

#include <chrono>

#include "telerobot/error.hpp"

namespace telerobot::control {

LockstepSystem::LockstepSystem(const arm::RobotConfig& robot, EngineOptions options,
                               const arm::JointArray& q0)
    : local_(robot, q0),
      engine_(robot, *local_.fifos, std::move(options), local_.loop.setpoint()),
      period_s_(robot.control_period_s) {}

namespace {
// In lockstep everything happens in step: a motion that ends has its summary on disk and the
// retention applied before the step returns.
constexpr std::chrono::seconds kSettle{10};
}  // namespace

void LockstepSystem::step(PumpOutput* out) {
  PumpOutput scratch;
  const bool was_busy = engine_.busy();
  engine_.pump(out != nullptr ? *out : scratch);
  if (was_busy && !engine_.busy()) engine_.settle_history(kSettle);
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
  engine_.settle_history(kSettle);
  return *engine_.motion(started.id);
}

}  // namespace telerobot::control
