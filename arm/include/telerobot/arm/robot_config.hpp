#pragma once
// The arm's description, loaded from config/robot.json (the single source of truth).
// SI units: metres, seconds, radians.
#include <array>
#include <cstdint>
#include <filesystem>
#include <numbers>
#include <string>

#include "telerobot/core/safety_zones.hpp"
#include "telerobot/rt/types.hpp"

namespace telerobot::arm {

using rt::JointArray;
using rt::kJoints;

struct JointConfig {
  std::string name;
  std::string axis;               // "yaw" (waist) or "pitch" (shoulder, elbow)
  double min = 0.0;               // rad
  double max = 0.0;               // rad
  double max_velocity = 0.0;      // rad/s
  double max_acceleration = 0.0;  // rad/s^2
};

struct DynamicsConfig {
  double upper_arm_mass_kg = 2.0;
  double forearm_mass_kg = 1.2;
  double payload_mass_kg = 0.3;
  double link_radius_m = 0.03;
  JointArray armature_kg_m2{};       // reflected rotor inertia
  JointArray joint_damping_n_m_s{};  // viscous friction
  JointArray joint_friction_n_m{};   // Coulomb friction
  JointArray torque_limit_n_m{};     // amplifier torque limit
  int physics_substeps = 4;          // physics steps per control period
};

struct ServoConfig {
  int64_t encoder_counts_per_rev = 819200;
  int dac_bits = 16;
  double dac_full_scale_rad_s = 2.0;           // velocity command at the largest D/A code
  JointArray amplifier_velocity_gain_n_m_s{};  // amplifier's own velocity loop (P part)
  // Amplifier's velocity loop, I part: torque per radian of integrated velocity error. It
  // is what holds a joint against gravity at a zero command.
  JointArray amplifier_integral_gain_n_m_per_rad{};
  JointArray kp_per_s{};              // position loop, proportional
  JointArray ki_per_s2{};             // position loop, integral
  double integral_limit_rad_s = 0.3;  // anti-windup bound on the integral term
  // Acceleration feed-forward: the velocity command leads by this time times the reference
  // acceleration, to make up for the amplifier's velocity lag.
  JointArray acceleration_feedforward_s{};
  // The amplifiers' command-loss watchdog: a D/A command not refreshed for more than this
  // many control periods counts as zero, so the arm comes to rest when the controller dies.
  int command_timeout_periods = 20;

  // Largest D/A code, 2^(dac_bits-1) - 1. The amplifier clamps codes to +-this, so the
  // velocity command is symmetric. @note real-time safe.
  int32_t max_dac_code() const noexcept { return (int32_t{1} << (dac_bits - 1)) - 1; }
  // Velocity command of one D/A code step. @note real-time safe.
  double rad_s_per_code() const noexcept { return dac_full_scale_rad_s / max_dac_code(); }
  // Joint angle of one encoder count. @note real-time safe.
  double rad_per_count() const noexcept {
    return 2.0 * std::numbers::pi / static_cast<double>(encoder_counts_per_rev);
  }
};

struct RobotConfig {
  std::string name;
  double control_period_s = 0.001;
  double shoulder_height_m = 0.25;
  double upper_arm_m = 0.25;
  double forearm_m = 0.25;
  std::array<JointConfig, kJoints> joints{};
  JointArray home{};
  DynamicsConfig dynamics{};
  ServoConfig servo{};
  core::SafetyZones safety{};  // optional "safety" section

  JointArray max_velocity() const;
  JointArray max_acceleration() const;
  JointArray joint_min() const;
  JointArray joint_max() const;

  // Throws telerobot::Error (invalid) naming the file and the field on a bad file.
  static RobotConfig load(const std::filesystem::path& file);
  static RobotConfig from_json_text(const std::string& text);
};

}  // namespace telerobot::arm
