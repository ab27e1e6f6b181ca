#pragma once
// The simulated arm: a MuJoCo model of the same arm behind the servo interface.
// Each joint is driven like the paper's servo amplifiers: the signed D/A code becomes a
// velocity command (quantised), the amplifier's PI velocity loop produces a torque that is
// clamped to its limit, and MuJoCo integrates it against link inertia, gravity and
// friction. Positions come back as quantised encoder counts.
#include <memory>
#include <string>

#include "telerobot/arm/robot_config.hpp"
#include "telerobot/rt/servo_interface.hpp"

struct mjModel_;
struct mjData_;

namespace telerobot::arm {

// MJCF text of the arm, generated from the config (the single source of truth).
std::string make_mjcf(const RobotConfig& config);

class SimulatedArm final : public rt::ServoInterface {
 public:
  // Allocates the MuJoCo model and data; starts at `q0` at rest.
  SimulatedArm(const RobotConfig& config, const JointArray& q0);
  ~SimulatedArm() override;
  SimulatedArm(const SimulatedArm&) = delete;
  SimulatedArm& operator=(const SimulatedArm&) = delete;

  void read_counts(rt::CountArray& counts) noexcept override;
  void write_dac(const rt::DacArray& codes) noexcept override;
  void advance(double period_s) noexcept override;

  // Ground truth for tests (not available on real hardware).
  JointArray true_position() const noexcept;
  JointArray true_velocity() const noexcept;
  JointArray applied_torque() const noexcept;
  // Velocity command the amplifiers act on, after D/A clamping and quantisation (rad/s).
  JointArray velocity_command() const noexcept;
  // End-effector site position as MuJoCo computes it (after forward kinematics).
  std::array<double, 3> site_position() const noexcept;
  // Sets the joint angles (at rest, velocity command zero, amplifier integrals holding the
  // gravity torque) and recomputes the kinematics. Throws Error(invalid) outside the joint
  // ranges. Not real-time safe.
  void set_position(const JointArray& q);

 private:
  RobotConfig config_;
  mjModel_* model_ = nullptr;
  mjData_* data_ = nullptr;
  int site_id_ = -1;
  JointArray velocity_command_{};  // rad/s after D/A quantisation
  JointArray amp_integral_{};      // amplifier integral state (rad)
  JointArray torque_{};
};

}  // namespace telerobot::arm
