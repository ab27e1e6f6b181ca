#include "telerobot/control/local_loop.hpp"

namespace telerobot::control {

rt::LoopConfig make_loop_config(const arm::RobotConfig& robot) {
  rt::LoopConfig c;
  c.period_s = robot.control_period_s;
  c.encoder_counts_per_rev = robot.servo.encoder_counts_per_rev;
  c.dac_bits = robot.servo.dac_bits;
  c.dac_full_scale_rad_s = robot.servo.dac_full_scale_rad_s;
  c.kp_per_s = robot.servo.kp_per_s;
  c.ki_per_s2 = robot.servo.ki_per_s2;
  c.integral_limit_rad_s = robot.servo.integral_limit_rad_s;
  c.acceleration_feedforward_s = robot.servo.acceleration_feedforward_s;
  for (std::size_t i = 0; i < rt::kJoints; ++i) {
    c.q_min[i] = robot.joints[i].min;
    c.q_max[i] = robot.joints[i].max;
    c.max_velocity[i] = robot.joints[i].max_velocity;
    c.max_acceleration[i] = robot.joints[i].max_acceleration;
  }
  return c;
}

LocalLoop::LocalLoop(const arm::RobotConfig& robot, const arm::JointArray& q0)
    : fifos(std::make_unique<rt::LoopFifos>()), arm(robot, q0), loop(make_loop_config(robot), arm, *fifos) {
  loop.initialise();
}

}  // namespace telerobot::control
