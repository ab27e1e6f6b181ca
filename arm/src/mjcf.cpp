// MJCF of the arm, generated from RobotConfig so that the simulation can never disagree with
// the kinematics: the same link lengths, the same joint zeros and the same pitch sign.
#include <limits>
#include <sstream>

#include "telerobot/arm/simulated_arm.hpp"

namespace telerobot::arm {
namespace {

constexpr double kGravityMS2 = 9.81;

// Both pitch joints turn about -y: a positive angle then turns the link's +x towards +z,
// which is the kinematics' "positive q2 raises the arm".
constexpr const char* kPitchAxis = "0 -1 0";
constexpr const char* kYawAxis = "0 0 1";

void joint(std::ostream& out, const RobotConfig& config, std::size_t i, const char* axis,
           const char* indent) {
  const JointConfig& j = config.joints[i];
  const DynamicsConfig& dyn = config.dynamics;
  out << indent << "<joint name=\"" << j.name << "\" type=\"hinge\" axis=\"" << axis
      << "\" limited=\"true\" range=\"" << j.min << ' ' << j.max << "\" armature=\"" << dyn.armature_kg_m2[i]
      << "\" damping=\"" << dyn.joint_damping_n_m_s[i] << "\" frictionloss=\"" << dyn.joint_friction_n_m[i]
      << "\"/>\n";
}

void link_geom(std::ostream& out, const char* name, double length_m, double mass_kg, double radius_m,
               const char* indent) {
  out << indent << "<geom name=\"" << name << "\" type=\"capsule\" fromto=\"0 0 0 " << length_m
      << " 0 0\" size=\"" << radius_m << "\" mass=\"" << mass_kg << "\"/>\n";
}

}  // namespace

std::string make_mjcf(const RobotConfig& config) {
  const DynamicsConfig& dyn = config.dynamics;
  std::ostringstream out;
  // Round-trip precision: the site must match Kinematics::forward to ~1e-15 m.
  out.precision(std::numeric_limits<double>::max_digits10);
  out << "<mujoco model=\"" << config.name << "\">\n"
      << "  <compiler angle=\"radian\" inertiafromgeom=\"true\"/>\n"
      << "  <option timestep=\"" << config.control_period_s / dyn.physics_substeps << "\" gravity=\"0 0 "
      << -kGravityMS2
      << "\" integrator=\"Euler\">\n"
      // The arm cannot hit itself in its joint ranges, so contacts only cost time.
      << "    <flag contact=\"disable\"/>\n"
      << "  </option>\n"
      << "  <worldbody>\n"
      << "    <geom name=\"column\" type=\"cylinder\" fromto=\"0 0 0 0 0 " << config.shoulder_height_m
      << "\" size=\"" << dyn.link_radius_m
      << "\" contype=\"0\" conaffinity=\"0\"/>\n"
      // Shoulder and waist axes intersect, so both joints sit at the shoulder point.
      << "    <body name=\"upper_arm\" pos=\"0 0 " << config.shoulder_height_m << "\">\n";
  joint(out, config, 0, kYawAxis, "      ");
  joint(out, config, 1, kPitchAxis, "      ");
  link_geom(out, "upper_arm", config.upper_arm_m, dyn.upper_arm_mass_kg, dyn.link_radius_m, "      ");
  out << "      <body name=\"forearm\" pos=\"" << config.upper_arm_m << " 0 0\">\n";
  joint(out, config, 2, kPitchAxis, "        ");
  link_geom(out, "forearm", config.forearm_m, dyn.forearm_mass_kg, dyn.link_radius_m, "        ");
  if (dyn.payload_mass_kg > 0.0) {
    out << "        <geom name=\"payload\" type=\"sphere\" pos=\"" << config.forearm_m << " 0 0\" size=\""
        << dyn.link_radius_m << "\" mass=\"" << dyn.payload_mass_kg << "\"/>\n";
  }
  out << "        <site name=\"ee\" pos=\"" << config.forearm_m << " 0 0\" size=\"0.01\"/>\n"
      << "      </body>\n"
      << "    </body>\n"
      << "  </worldbody>\n"
      << "  <actuator>\n";
  for (std::size_t i = 0; i < kJoints; ++i) {
    const double limit = dyn.torque_limit_n_m[i];
    out << "    <motor name=\"" << config.joints[i].name << "\" joint=\"" << config.joints[i].name
        << "\" gear=\"1\" ctrllimited=\"true\" ctrlrange=\"" << -limit << ' ' << limit << "\"/>\n";
  }
  out << "  </actuator>\n"
      << "</mujoco>\n";
  return out.str();
}

}  // namespace telerobot::arm
