#include "telerobot/plant/simulated_arm.hpp"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <memory>
#include <mutex>
#include <numbers>

#include "servo_amplifier.hpp"
#include "telerobot/error.hpp"

namespace telerobot::plant {
namespace {

constexpr const char* kModelFileName = "telerobot_arm.xml";
// set_position() accepts angles this far outside a range (rounding of a pose on the limit).
constexpr double kRangeToleranceRad = 1e-9;

// Compiles MJCF text through MuJoCo's in-memory file system, so no temporary file exists.
mjModel* compile_model(const std::string& xml) {
  // mjVFS holds 2000 file names of 1000 bytes: far too big for the stack.
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  if (mj_makeEmptyFileVFS(vfs.get(), kModelFileName, static_cast<int>(xml.size())) != 0) {
    throw Error(ErrorKind::internal, "simulation_error", "MuJoCo: cannot create the in-memory model file");
  }
  const int index = mj_findFileVFS(vfs.get(), kModelFileName);
  std::memcpy(vfs->filedata[index], xml.data(), xml.size());
  char error[1024] = "";
  mjModel* model = mj_loadXML(kModelFileName, vfs.get(), error, sizeof error);
  mj_deleteVFS(vfs.get());
  if (model == nullptr) {
    throw Error(ErrorKind::internal, "simulation_error",
                std::string("MuJoCo rejected the arm model: ") + error);
  }
  return model;
}

// MuJoCo's warnings and errors, from any thread (the loop's too): counted and the last
// message kept in a fixed buffer. No allocation, no lock to wait on, no printing: MuJoCo's
// own handlers print from inside mj_step, which runs on the real-time thread.
std::atomic<uint64_t> g_warnings{0};
std::atomic<uint64_t> g_errors{0};
std::atomic_flag g_message_busy = ATOMIC_FLAG_INIT;
char g_message[256] = "";

void keep_message(const char* kind, const char* msg) noexcept {
  if (g_message_busy.test_and_set(std::memory_order_acquire)) return;  // another is writing: skip
  std::size_t n = 0;
  for (const char* p = kind; *p != '\0' && n + 1 < sizeof g_message; ++p) g_message[n++] = *p;
  for (const char* p = msg; p != nullptr && *p != '\0' && n + 1 < sizeof g_message; ++p) g_message[n++] = *p;
  g_message[n] = '\0';
  g_message_busy.clear(std::memory_order_release);
}

void on_mujoco_warning(const char* msg) noexcept {
  g_warnings.fetch_add(1, std::memory_order_relaxed);
  keep_message("warning: ", msg);
}

// MuJoCo expects an error handler not to return; the errors it raises are allocation
// failures of mjData's arena, which this fixed model never meets. Counted, so that they show.
void on_mujoco_error(const char* msg) noexcept {
  g_errors.fetch_add(1, std::memory_order_relaxed);
  keep_message("error: ", msg);
}

AmplifierGains gains(const PlantConfig& config, std::size_t i) noexcept {
  const PlantJoint& j = config.joints[i];
  return {j.amplifier_velocity_gain_n_m_s, j.amplifier_integral_gain_n_m_per_rad, j.torque_limit_n_m};
}

}  // namespace

void install_mujoco_handlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    mju_user_warning = on_mujoco_warning;
    mju_user_error = on_mujoco_error;
  });
}

MujocoDiagnostics mujoco_diagnostics() {
  MujocoDiagnostics d;
  d.warnings = g_warnings.load(std::memory_order_relaxed);
  d.errors = g_errors.load(std::memory_order_relaxed);
  if (!g_message_busy.test_and_set(std::memory_order_acquire)) {
    d.last_message = g_message;
    g_message_busy.clear(std::memory_order_release);
  }
  return d;
}

SimulatedArm::SimulatedArm(const PlantConfig& config, const JointArray& q0)
    : config_(config),
      command_timeout_substeps_(static_cast<long>(config.command_timeout_periods) * config.physics_substeps) {
  install_mujoco_handlers();
  model_ = compile_model(make_mjcf(config_));
  data_ = mj_makeData(model_);
  if (data_ == nullptr) {
    mj_deleteModel(model_);
    throw Error(ErrorKind::internal, "simulation_error", "MuJoCo: cannot allocate the simulation data");
  }
  site_id_ = mj_name2id(model_, mjOBJ_SITE, "ee");
  // The generated model has exactly one hinge dof and one motor per joint, in joint order;
  // everything below indexes qpos, qvel and ctrl by joint number on that basis.
  if (model_->nq != static_cast<int>(kJoints) || model_->nv != static_cast<int>(kJoints) ||
      model_->nu != static_cast<int>(kJoints) || site_id_ < 0) {
    mj_deleteData(data_);
    mj_deleteModel(model_);
    throw Error(ErrorKind::internal, "simulation_error",
                "MuJoCo: the generated arm model has an unexpected shape");
  }
  try {
    set_position(q0);
  } catch (...) {
    mj_deleteData(data_);
    mj_deleteModel(model_);
    throw;
  }
}

SimulatedArm::~SimulatedArm() {
  mj_deleteData(data_);
  mj_deleteModel(model_);
}

void SimulatedArm::read_counts(rt::CountArray& counts) noexcept {
  const double counts_per_rad = config_.counts_per_rad();
  for (std::size_t i = 0; i < kJoints; ++i) counts[i] = std::llround(data_->qpos[i] * counts_per_rad);
}

void SimulatedArm::write_dac(const rt::DacArray& codes) noexcept {
  const int32_t max_code = config_.max_dac_code();
  for (std::size_t i = 0; i < kJoints; ++i) {
    velocity_command_[i] = std::clamp(codes[i], -max_code, max_code) * config_.rad_s_per_code();
  }
  substeps_since_command_ = 0;
  command_lost_ = false;
}

void SimulatedArm::advance(double period_s) noexcept {
  if (!(period_s > 0.0)) return;
  const long steps = std::max(1L, std::lround(period_s / model_->opt.timestep));
  PeriodStart& s = period_start_;
  for (std::size_t i = 0; i < kJoints; ++i) {
    s.qpos[i] = data_->qpos[i];
    s.qvel[i] = data_->qvel[i];
    s.qacc_warmstart[i] = data_->qacc_warmstart[i];
  }
  s.time = data_->time;
  s.velocity_command = velocity_command_;
  s.amp_integral = amp_integral_;
  s.substeps_since_command = substeps_since_command_;
  s.command_lost = command_lost_;
  s.command_timeouts = command_timeouts_;
  s.steps = steps;
  integrate(steps);
}

void SimulatedArm::write_dac_now(const rt::DacArray& codes, double since_period_s) noexcept {
  PeriodStart& s = period_start_;
  const double before_steps = std::ceil(since_period_s / model_->opt.timestep - 1e-9);
  if (s.steps == 0 || !(before_steps < static_cast<double>(s.steps))) {
    // No period to integrate again, or its last substep began before: from the next advance().
    s.steps = 0;
    write_dac(codes);
    return;
  }
  const long before = before_steps > 0.0 ? static_cast<long>(before_steps) : 0;
  for (std::size_t i = 0; i < kJoints; ++i) {
    data_->qpos[i] = s.qpos[i];
    data_->qvel[i] = s.qvel[i];
    data_->qacc_warmstart[i] = s.qacc_warmstart[i];
  }
  data_->time = s.time;
  velocity_command_ = s.velocity_command;
  amp_integral_ = s.amp_integral;
  substeps_since_command_ = s.substeps_since_command;
  command_lost_ = s.command_lost;
  command_timeouts_ = s.command_timeouts;
  const long steps = s.steps;
  s.steps = 0;
  integrate(before);
  write_dac(codes);
  integrate(steps - before);
}

void SimulatedArm::integrate(long steps) noexcept {
  const double dt_s = model_->opt.timestep;
  for (long step = 0; step < steps; ++step) {
    if (!command_lost_ && substeps_since_command_++ >= command_timeout_substeps_) {
      // What a drive does on command loss: a zero velocity command, which its velocity loop
      // turns into braking to rest and then holding against gravity.
      velocity_command_ = JointArray{};
      command_lost_ = true;
      ++command_timeouts_;
    }
    // The amplifier samples the velocity once per substep, like an analogue loop would
    // continuously; ctrl then stays constant while MuJoCo integrates the substep.
    for (std::size_t i = 0; i < kJoints; ++i) {
      const double error_rad_s = velocity_command_[i] - data_->qvel[i];
      torque_[i] = amplifier_torque(gains(config_, i), amp_integral_[i], error_rad_s, dt_s);
      data_->ctrl[i] = torque_[i];
    }
    mj_step(model_, data_);
  }
}

JointArray SimulatedArm::true_position() const noexcept {
  JointArray q{};
  for (std::size_t i = 0; i < kJoints; ++i) q[i] = data_->qpos[i];
  return q;
}

JointArray SimulatedArm::true_velocity() const noexcept {
  JointArray qd{};
  for (std::size_t i = 0; i < kJoints; ++i) qd[i] = data_->qvel[i];
  return qd;
}

JointArray SimulatedArm::applied_torque() const noexcept {
  // actuator_force is what MuJoCo applied (after its own ctrlrange clamp); gear is 1.
  JointArray tau{};
  for (std::size_t i = 0; i < kJoints; ++i) tau[i] = data_->actuator_force[i];
  return tau;
}

JointArray SimulatedArm::velocity_command() const noexcept {
  return velocity_command_;
}

std::array<double, 3> SimulatedArm::site_position() const noexcept {
  // After mj_step the poses in data_ belong to the state before the last integration, so
  // recompute them for the current joint angles.
  mj_kinematics(model_, data_);
  const mjtNum* p = data_->site_xpos + 3 * site_id_;
  return {p[0], p[1], p[2]};
}

void SimulatedArm::set_position(const JointArray& q) {
  for (std::size_t i = 0; i < kJoints; ++i) {
    const PlantJoint& joint = config_.joints[i];
    if (!(q[i] >= joint.min_rad - kRangeToleranceRad && q[i] <= joint.max_rad + kRangeToleranceRad)) {
      throw Error(ErrorKind::invalid, "invalid_position",
                  "simulated arm: joint '" + joint.name + "' position " + std::to_string(q[i]) +
                      " rad is outside its range [" + std::to_string(joint.min_rad) + ", " +
                      std::to_string(joint.max_rad) + "]");
    }
  }
  mj_resetData(model_, data_);
  for (std::size_t i = 0; i < kJoints; ++i) data_->qpos[i] = q[i];
  mj_forward(model_, data_);
  // At rest qfrc_bias is the gravity torque; preloading the amplifier integrals with it puts
  // the arm in equilibrium, so the first control periods see no sag transient.
  command_lost_ = true;
  for (std::size_t i = 0; i < kJoints; ++i) {
    velocity_command_[i] = 0.0;
    amp_integral_[i] = amplifier_preload(gains(config_, i), data_->qfrc_bias[i]);
    torque_[i] = gains(config_, i).ki_n_m_per_rad * amp_integral_[i];
    data_->ctrl[i] = torque_[i];
  }
  mj_forward(model_, data_);
  period_start_.steps = 0;  // a new state: no period to integrate again
}

}  // namespace telerobot::plant
