#include "telerobot/control/local_loop.hpp"

namespace telerobot::control {

namespace {
void forward(const void* context, const rt::JointArray& q, std::array<double, 3>& x) noexcept {
  const arm::Vec3 p = static_cast<const arm::Kinematics*>(context)->forward(q);
  x = {p[0], p[1], p[2]};
}
}  // namespace

rt::LoopConfig make_loop_config(const arm::RobotConfig& robot, const arm::Kinematics* kinematics) {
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
  const core::SafetyZones& zones = robot.safety;
  if (zones.enabled && kinematics != nullptr) {
    c.zones.enabled = true;
    c.zones.margin_m = zones.margin_m;
    for (int i = 0; i < 3; ++i) {
      c.zones.workspace_min[static_cast<std::size_t>(i)] = zones.workspace.min[i];
      c.zones.workspace_max[static_cast<std::size_t>(i)] = zones.workspace.max[i];
    }
    for (const core::ZoneBox& box : zones.keep_out) {
      if (c.zones.keep_out_count >= c.zones.keep_out.size()) break;  // the config allows 8
      auto& b = c.zones.keep_out[c.zones.keep_out_count++];
      for (int i = 0; i < 3; ++i) {
        b.min[static_cast<std::size_t>(i)] = box.min[i];
        b.max[static_cast<std::size_t>(i)] = box.max[i];
      }
    }
    c.zones.forward = &forward;
    c.zones.context = kinematics;
  }
  return c;
}

LocalLoop::LocalLoop(const arm::RobotConfig& robot, const arm::JointArray& q0)
    : fifos(std::make_unique<rt::LoopFifos>()),
      kinematics(std::make_unique<arm::Kinematics>(robot)),
      arm(robot, q0),
      loop(make_loop_config(robot, kinematics.get()), arm, *fifos) {
  loop.initialise();
}

}  // namespace telerobot::control
