#pragma once
// The real-time half of the local controller on the simulated arm: FIFOs, arm and control
// loop, built once at configuration time and then driven by a clock (RtThread for wall-clock
// time, LockstepSystem for as-fast-as-possible deterministic runs).
#include <memory>

#include "telerobot/arm/kinematics.hpp"
#include "telerobot/arm/simulated_arm.hpp"
#include "telerobot/rt/control_loop.hpp"

namespace telerobot::control {

// `kinematics` (kept alive by the caller) lets the loop check the safety zones; without it
// the loop does not.
rt::LoopConfig make_loop_config(const arm::RobotConfig& robot, const arm::Kinematics* kinematics = nullptr);

struct LocalLoop {
  LocalLoop(const arm::RobotConfig& robot, const arm::JointArray& q0);
  std::unique_ptr<rt::LoopFifos> fifos;
  std::unique_ptr<arm::Kinematics> kinematics;  // the zone guard's forward kinematics
  arm::SimulatedArm arm;
  rt::ControlLoop loop;
};

}  // namespace telerobot::control
