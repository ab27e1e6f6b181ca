#pragma once
// What the simulated plant needs to know of the arm: geometry, masses, friction, the servo
// amplifiers, the encoders and the D/A converters. A plain struct, so that the plant depends
// on nothing but the real-time core's servo interface; the local controller fills it from the
// robot description (control/local_loop.hpp, make_plant_config). SI units.
#include <array>
#include <cstdint>
#include <numbers>
#include <string>

#include "telerobot/rt/types.hpp"

namespace telerobot::plant {

using rt::JointArray;
using rt::kJoints;

enum class JointAxis { yaw, pitch };  // yaw: about +z; pitch: raises the link's +x towards +z

struct PlantJoint {
  std::string name;
  JointAxis axis = JointAxis::pitch;
  double min_rad = 0.0;
  double max_rad = 0.0;
  double armature_kg_m2 = 0.0;                       // reflected rotor inertia
  double damping_n_m_s = 0.0;                        // viscous friction
  double friction_n_m = 0.0;                         // Coulomb friction
  double torque_limit_n_m = 0.0;                     // amplifier torque limit
  double amplifier_velocity_gain_n_m_s = 0.0;        // amplifier velocity loop, P part
  double amplifier_integral_gain_n_m_per_rad = 0.0;  // I part: holds the joint against gravity
};

struct PlantConfig {
  std::string name = "arm";
  double control_period_s = 0.001;
  int physics_substeps = 4;  // physics steps per control period
  // Geometry: waist and shoulder axes meet at the shoulder, above the base.
  double shoulder_height_m = 0.25;
  double upper_arm_m = 0.25;
  double forearm_m = 0.25;
  double upper_arm_mass_kg = 2.0;
  double forearm_mass_kg = 1.2;
  double payload_mass_kg = 0.3;
  double link_radius_m = 0.03;
  std::array<PlantJoint, kJoints> joints{};
  // Encoders and D/A converters.
  int64_t encoder_counts_per_rev = 819200;
  int dac_bits = 16;
  double dac_full_scale_rad_s = 2.0;  // velocity command at the largest D/A code
  // The amplifiers' command-loss watchdog, in control periods.
  int command_timeout_periods = 20;

  // Largest D/A code, 2^(dac_bits-1) - 1. @note real-time safe.
  int32_t max_dac_code() const noexcept { return (int32_t{1} << (dac_bits - 1)) - 1; }
  // Velocity command of one D/A code step. @note real-time safe.
  double rad_s_per_code() const noexcept { return dac_full_scale_rad_s / max_dac_code(); }
  double counts_per_rad() const noexcept {
    return static_cast<double>(encoder_counts_per_rev) / (2.0 * std::numbers::pi);
  }
};

}  // namespace telerobot::plant
