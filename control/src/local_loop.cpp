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

plant::PlantConfig make_plant_config(const arm::RobotConfig& robot) {
  plant::PlantConfig p;
  p.name = robot.name;
  p.control_period_s = robot.control_period_s;
  p.physics_substeps = robot.dynamics.physics_substeps;
  p.shoulder_height_m = robot.shoulder_height_m;
  p.upper_arm_m = robot.upper_arm_m;
  p.forearm_m = robot.forearm_m;
  p.upper_arm_mass_kg = robot.dynamics.upper_arm_mass_kg;
  p.forearm_mass_kg = robot.dynamics.forearm_mass_kg;
  p.payload_mass_kg = robot.dynamics.payload_mass_kg;
  p.link_radius_m = robot.dynamics.link_radius_m;
  for (std::size_t i = 0; i < rt::kJoints; ++i) {
    const arm::JointConfig& j = robot.joints[i];
    plant::PlantJoint& pj = p.joints[i];
    pj.name = j.name;
    pj.axis = j.axis == "yaw" ? plant::JointAxis::yaw : plant::JointAxis::pitch;
    pj.min_rad = j.min;
    pj.max_rad = j.max;
    pj.armature_kg_m2 = robot.dynamics.armature_kg_m2[i];
    pj.damping_n_m_s = robot.dynamics.joint_damping_n_m_s[i];
    pj.friction_n_m = robot.dynamics.joint_friction_n_m[i];
    pj.torque_limit_n_m = robot.dynamics.torque_limit_n_m[i];
    pj.amplifier_velocity_gain_n_m_s = robot.servo.amplifier_velocity_gain_n_m_s[i];
    pj.amplifier_integral_gain_n_m_per_rad = robot.servo.amplifier_integral_gain_n_m_per_rad[i];
  }
  p.encoder_counts_per_rev = robot.servo.encoder_counts_per_rev;
  p.dac_bits = robot.servo.dac_bits;
  p.dac_full_scale_rad_s = robot.servo.dac_full_scale_rad_s;
  p.command_timeout_periods = robot.servo.command_timeout_periods;
  return p;
}

LocalLoop::LocalLoop(const arm::RobotConfig& robot, const arm::JointArray& q0)
    : fifos(std::make_unique<rt::LoopFifos>()),
      kinematics(std::make_unique<arm::Kinematics>(robot)),
      arm(make_plant_config(robot), q0),
      loop(make_loop_config(robot, kinematics.get()), arm, *fifos) {
  loop.initialise();
}

}  // namespace telerobot::control
