#pragma once
// The real-time half of the local controller on the simulated arm: FIFOs, the simulated plant
// (plant/) and the control loop (rt_core/), built once at configuration time from the robot
// description (arm/) and then driven by a clock (RtThread for wall-clock time, LockstepSystem
// for as-fast-as-possible deterministic runs). This is where the description meets the
// real-time side: the loop and the plant get plain config structs made here.
#include <memory>

#include "telerobot/arm/kinematics.hpp"
#include "telerobot/arm/robot_config.hpp"
#include "telerobot/plant/simulated_arm.hpp"
#include "telerobot/rt/control_loop.hpp"

namespace telerobot::control {

// `kinematics` (kept alive by the caller) lets the loop check the safety zones; without it
// the loop does not.
rt::LoopConfig make_loop_config(const arm::RobotConfig& robot, const arm::Kinematics* kinematics = nullptr);
// What the simulated plant needs of the robot description.
plant::PlantConfig make_plant_config(const arm::RobotConfig& robot);

struct LocalLoop {
  LocalLoop(const arm::RobotConfig& robot, const arm::JointArray& q0);
  std::unique_ptr<rt::LoopFifos> fifos;
  std::unique_ptr<arm::Kinematics> kinematics;  // the zone guard's forward kinematics
  plant::SimulatedArm arm;
  rt::ControlLoop loop;
};

}  // namespace telerobot::control
