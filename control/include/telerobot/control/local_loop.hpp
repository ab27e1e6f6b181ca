#pragma once
// The real-time half of the local controller on the simulated arm: FIFOs, arm and control
// loop, built once at configuration time and then driven by a clock (RtThread for wall-clock
// time, LockstepSystem for as-fast-as-possible deterministic runs).
#include <memory>

#include "telerobot/arm/simulated_arm.hpp"
#include "telerobot/rt/control_loop.hpp"

namespace telerobot::control {

rt::LoopConfig make_loop_config(const arm::RobotConfig& robot);

struct LocalLoop {
  LocalLoop(const arm::RobotConfig& robot, const arm::JointArray& q0);
  std::unique_ptr<rt::LoopFifos> fifos;
  arm::SimulatedArm arm;
  rt::ControlLoop loop;
};

}  // namespace telerobot::control
