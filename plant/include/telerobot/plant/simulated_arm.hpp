#pragma once
// The simulated plant, run by the real-time thread through rt::ServoInterface (it stands where
// real servo hardware would). It knows the arm only through PlantConfig.
// The simulated arm: a MuJoCo model of the same arm behind the servo interface.
// Each joint is driven like the paper's servo amplifiers: the signed D/A code becomes a
// velocity command (quantised), the amplifier's PI velocity loop produces a torque that is
// clamped to its limit, and MuJoCo integrates it against link inertia, gravity and
// friction. Positions come back as quantised encoder counts.
// Like a real drive with a command-loss watchdog, an amplifier whose command is not
// refreshed by write_dac() for more than servo.command_timeout_periods acts on a zero
// command: the arm decelerates to rest and holds, should the controller die or wedge.
#include <cstdint>
#include <memory>
#include <string>

#include "telerobot/plant/plant_config.hpp"
#include "telerobot/rt/servo_interface.hpp"

struct mjModel_;
struct mjData_;

namespace telerobot::plant {

// MJCF text of the arm, generated from the config (the robot description is the single
// source of truth; the plant config is filled from it).
std::string make_mjcf(const PlantConfig& config);

// MuJoCo's warning and error handlers, installed once when the first arm is made: they count
// and keep the last message, and never print (MuJoCo's own print from inside mj_step, on the
// real-time thread). The non-real-time side reads the counts (/metrics) and logs news.
void install_mujoco_handlers();
struct MujocoDiagnostics {
  uint64_t warnings = 0;
  uint64_t errors = 0;
  std::string last_message;
};
MujocoDiagnostics mujoco_diagnostics();

class SimulatedArm final : public rt::ServoInterface {
 public:
  // Allocates the MuJoCo model and data; starts at `q0` at rest.
  SimulatedArm(const PlantConfig& config, const JointArray& q0);
  ~SimulatedArm() override;
  SimulatedArm(const SimulatedArm&) = delete;
  SimulatedArm& operator=(const SimulatedArm&) = delete;

  void read_counts(rt::CountArray& counts) noexcept override;
  // A fresh command: also restarts the command-loss watchdog. @note real-time safe.
  void write_dac(const rt::DacArray& codes) noexcept override;
  // Counts the periods since the last write_dac() (in physics substeps, so a fraction of a
  // period counts exactly) and zeroes the command once they exceed the timeout.
  // @note real-time safe.
  void advance(double period_s) noexcept override;
  // A command between two periods (an estop): the period advance() last integrated is
  // integrated again from its start, the substeps that began before `since_period_s` with the
  // command they had and the rest with `codes`, so the arm feels it from the next substep
  // boundary, as it would feel a drive's D/A changing then. Once per period; past the period's
  // end, or a second time in it, the codes apply from the next advance(), as write_dac()'s do.
  // @note real-time safe.
  void write_dac_now(const rt::DacArray& codes, double since_period_s) noexcept override;

  // Whether the amplifiers act on a zero command because none came in time (also true
  // before the first write_dac() and after set_position()). @note real-time safe.
  bool command_lost() const noexcept { return command_lost_; }
  // Times the watchdog zeroed a live command stream. @note real-time safe.
  uint64_t command_timeouts() const noexcept { return command_timeouts_; }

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
  PlantConfig config_;
  mjModel_* model_ = nullptr;
  mjData_* data_ = nullptr;
  int site_id_ = -1;
  JointArray velocity_command_{};  // rad/s after D/A quantisation
  JointArray amp_integral_{};      // amplifier integral state (rad)
  JointArray torque_{};
  // Command-loss watchdog, in physics substeps.
  long command_timeout_substeps_ = 0;
  long substeps_since_command_ = 0;
  bool command_lost_ = true;
  uint64_t command_timeouts_ = 0;

  // The state at the start of the period advance() last integrated, for write_dac_now().
  struct PeriodStart {
    JointArray qpos{}, qvel{}, qacc_warmstart{};
    double time = 0.0;
    JointArray velocity_command{}, amp_integral{};
    long substeps_since_command = 0;
    bool command_lost = true;
    uint64_t command_timeouts = 0;
    long steps = 0;  // substeps of that period; 0: nothing to integrate again
  };
  void integrate(long steps) noexcept;
  PeriodStart period_start_;
};

}  // namespace telerobot::plant
