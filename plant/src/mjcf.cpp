// MJCF of the arm, generated from PlantConfig (filled from the robot description) so that the simulation can
// never disagree with the kinematics: the same link lengths, the same joint zeros and the same pitch sign.
#include <limits>
#include <sstream>

#include "telerobot/plant/simulated_arm.hpp"

namespace telerobot::plant {
namespace {

constexpr double kGravityMS2 = 9.81;

// Both pitch joints turn about -y: a positive angle then turns the link's +x towards +z,
// which is the kinematics' "positive q2 raises the arm".
constexpr const char* kPitchAxis = "0 -1 0";
constexpr const char* kYawAxis = "0 0 1";

void joint(std::ostream& out, const PlantConfig& config, std::size_t i, const char* axis,
           const char* indent) {
  const PlantJoint& j = config.joints[i];
  out << indent << "<joint name=\"" << j.name << "\" type=\"hinge\" axis=\"" << axis
      << "\" limited=\"true\" range=\"" << j.min_rad << ' ' << j.max_rad << "\" armature=\""
      << j.armature_kg_m2 << "\" damping=\"" << j.damping_n_m_s << "\" frictionloss=\"" << j.friction_n_m
      << "\"/>\n";
}

const char* axis_of(const PlantJoint& j) {
  return j.axis == JointAxis::yaw ? kYawAxis : kPitchAxis;
}

void link_geom(std::ostream& out, const char* name, double length_m, double mass_kg, double radius_m,
               const char* indent) {
  out << indent << "<geom name=\"" << name << "\" type=\"capsule\" fromto=\"0 0 0 " << length_m
      << " 0 0\" size=\"" << radius_m << "\" mass=\"" << mass_kg << "\"/>\n";
}

}  // namespace

std::string make_mjcf(const PlantConfig& config) {
  std::ostringstream out;
  // Round-trip precision: the site must match Kinematics::forward to ~1e-15 m.
  out.precision(std::numeric_limits<double>::max_digits10);
  out << "<mujoco model=\"" << config.name << "\">\n"
      << "  <compiler angle=\"radian\" inertiafromgeom=\"true\"/>\n"
      << "  <option timestep=\"" << config.control_period_s / config.physics_substeps << "\" gravity=\"0 0 "
      << -kGravityMS2
      << "\" integrator=\"Euler\">\n"
      // The arm cannot hit itself in its joint ranges, so contacts only cost time.
      << "    <flag contact=\"disable\"/>\n"
      << "  </option>\n"
      << "  <worldbody>\n"
      << "    <geom name=\"column\" type=\"cylinder\" fromto=\"0 0 0 0 0 " << config.shoulder_height_m
      << "\" size=\"" << config.link_radius_m
      << "\" contype=\"0\" conaffinity=\"0\"/>\n"
      // Shoulder and waist axes intersect, so both joints sit at the shoulder point.
      << "    <body name=\"upper_arm\" pos=\"0 0 " << config.shoulder_height_m << "\">\n";
  joint(out, config, 0, axis_of(config.joints[0]), "      ");
  joint(out, config, 1, axis_of(config.joints[1]), "      ");
  link_geom(out, "upper_arm", config.upper_arm_m, config.upper_arm_mass_kg, config.link_radius_m, "      ");
  out << "      <body name=\"forearm\" pos=\"" << config.upper_arm_m << " 0 0\">\n";
  joint(out, config, 2, axis_of(config.joints[2]), "        ");
  link_geom(out, "forearm", config.forearm_m, config.forearm_mass_kg, config.link_radius_m, "        ");
  if (config.payload_mass_kg > 0.0) {
    out << "        <geom name=\"payload\" type=\"sphere\" pos=\"" << config.forearm_m << " 0 0\" size=\""
        << config.link_radius_m << "\" mass=\"" << config.payload_mass_kg << "\"/>\n";
  }
  out << "        <site name=\"ee\" pos=\"" << config.forearm_m << " 0 0\" size=\"0.01\"/>\n"
      << "      </body>\n"
      << "    </body>\n"
      << "  </worldbody>\n"
      << "  <actuator>\n";
  for (std::size_t i = 0; i < kJoints; ++i) {
    const double limit = config.joints[i].torque_limit_n_m;
    out << "    <motor name=\"" << config.joints[i].name << "\" joint=\"" << config.joints[i].name
        << "\" gear=\"1\" ctrllimited=\"true\" ctrlrange=\"" << -limit << ' ' << limit << "\"/>\n";
  }
  out << "  </actuator>\n"
      << "</mujoco>\n";
  return out.str();
}

}  // namespace telerobot::plant
