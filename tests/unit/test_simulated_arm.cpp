// The simulated plant (plant/): the MuJoCo arm behind the servo interface: geometry, amplifier, encoder, D/A,
// the amplifiers' command-loss watchdog, and that the real-time calls do not allocate.
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <numbers>
#include <random>

#include "telerobot/arm/kinematics.hpp"
#include "telerobot/control/local_loop.hpp"
#include "telerobot/error.hpp"
#include "telerobot/plant/simulated_arm.hpp"

// ---- Allocation counting: every C++ allocation and every MuJoCo allocation of the process.
// The replaced operator delete frees what the replaced operator new got from aligned_alloc;
// GCC cannot see that pairing through inlining and warns about a mismatch that is not one.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
namespace {
std::atomic<long> g_allocations{0};

void* counted_alloc(std::size_t size, std::size_t alignment) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  const std::size_t rounded = (std::max<std::size_t>(size, 1) + alignment - 1) / alignment * alignment;
  return std::aligned_alloc(alignment, rounded);
}

void* mujoco_alloc(std::size_t size) {
  return counted_alloc(size, 64);
}
void mujoco_free(void* p) {
  std::free(p);
}

// Installed before main, so MuJoCo never mixes its own allocator with this one.
const bool g_mujoco_hooks = [] {
  mju_user_malloc = mujoco_alloc;
  mju_user_free = mujoco_free;
  return true;
}();
}  // namespace

void* operator new(std::size_t size) {
  if (void* p = counted_alloc(size, alignof(std::max_align_t))) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) {
  return operator new(size);
}
void* operator new(std::size_t size, std::align_val_t al) {
  if (void* p = counted_alloc(size, std::max(static_cast<std::size_t>(al), sizeof(void*)))) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size, std::align_val_t al) {
  return operator new(size, al);
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete(void* p, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept {
  std::free(p);
}

namespace telerobot::arm {
namespace {

// The plant, fed the plain config the local controller makes from the robot description.
using plant::SimulatedArm;
plant::PlantConfig plant_of(const RobotConfig& config) {
  return control::make_plant_config(config);
}
std::string make_mjcf(const RobotConfig& config) {
  return plant::make_mjcf(control::make_plant_config(config));
}
using plant::install_mujoco_handlers;
using plant::mujoco_diagnostics;
using plant::MujocoDiagnostics;

constexpr uint32_t kSeed = 4242;
constexpr double kGravity = 9.81;

RobotConfig shipped_config() {
  return RobotConfig::load(TELEROBOT_SOURCE_DIR "/config/robot.json");
}

double substep_s(const RobotConfig& c) {
  return c.control_period_s / c.dynamics.physics_substeps;
}

void run(SimulatedArm& arm, const RobotConfig& config, double duration_s) {
  const auto periods = std::lround(duration_s / config.control_period_s);
  for (long n = 0; n < periods; ++n) arm.advance(config.control_period_s);
}

// Writes `codes` every period, as the control loop does, so the command never times out.
void drive(SimulatedArm& arm, const RobotConfig& config, const rt::DacArray& codes, double duration_s) {
  const auto periods = std::lround(duration_s / config.control_period_s);
  for (long n = 0; n < periods; ++n) {
    arm.write_dac(codes);
    arm.advance(config.control_period_s);
  }
}

class SimulatedArmTest : public ::testing::Test {
 protected:
  RobotConfig config_ = shipped_config();
};

TEST_F(SimulatedArmTest, EeSiteMatchesKinematicsForwardOverRandomPoses) {
  const Kinematics kin(config_);
  SimulatedArm arm(plant_of(config_), config_.home);
  std::mt19937_64 rng(kSeed);
  double worst_m = 0.0;
  for (int n = 0; n < 2000; ++n) {
    JointArray q{};
    for (std::size_t i = 0; i < kJoints; ++i) {
      q[i] = std::uniform_real_distribution<double>(config_.joints[i].min, config_.joints[i].max)(rng);
    }
    arm.set_position(q);
    const auto site = arm.site_position();
    const Vec3 x = kin.forward(q);
    worst_m = std::max(worst_m, (Vec3(site[0], site[1], site[2]) - x).norm());
    EXPECT_EQ(arm.true_position(), q);
  }
  EXPECT_LT(worst_m, 1e-9);
}

TEST_F(SimulatedArmTest, SiteFollowsTheArmWhileItMoves) {
  const Kinematics kin(config_);
  SimulatedArm arm(plant_of(config_), config_.home);
  drive(arm, config_, {3000, 3000, -3000}, 0.2);
  const auto site = arm.site_position();
  EXPECT_LT((Vec3(site[0], site[1], site[2]) - kin.forward(arm.true_position())).norm(), 1e-12);
}

TEST_F(SimulatedArmTest, GeneratedModelFollowsLinkLengthsOfTheConfig) {
  RobotConfig longer = config_;
  longer.forearm_m = 0.40;
  longer.shoulder_height_m = 0.30;
  const std::string mjcf = make_mjcf(longer);
  EXPECT_NE(mjcf.find("<site name=\"ee\" pos=\"0.40000000000000002 0 0\""), std::string::npos) << mjcf;
  const JointArray q{0.3, 0.4, -1.0};
  SimulatedArm arm(plant_of(longer), q);
  const auto site = arm.site_position();
  const Vec3 expected = Kinematics(longer).forward(q);
  EXPECT_LT((Vec3(site[0], site[1], site[2]) - expected).norm(), 1e-12);
  SimulatedArm original(plant_of(config_), q);
  EXPECT_GT(std::abs(original.site_position()[2] - site[2]), 0.01);
}

TEST_F(SimulatedArmTest, GeneratedModelCarriesJointAndActuatorParameters) {
  const std::string mjcf = make_mjcf(config_);
  EXPECT_NE(mjcf.find("angle=\"radian\""), std::string::npos);
  EXPECT_NE(mjcf.find("contact=\"disable\""), std::string::npos);
  EXPECT_NE(mjcf.find("gravity=\"0 0 -9.8100000000000005\""), std::string::npos) << mjcf;
  EXPECT_NE(mjcf.find("ctrlrange=\"-60 60\""), std::string::npos);
  EXPECT_NE(mjcf.find("ctrlrange=\"-30 30\""), std::string::npos);
  EXPECT_NE(mjcf.find("name=\"elbow\" type=\"hinge\" axis=\"0 -1 0\""), std::string::npos);
  EXPECT_NE(mjcf.find("armature=\"0.59999999999999998\""), std::string::npos);
  EXPECT_NE(mjcf.find("frictionloss=\"0.20000000000000001\""), std::string::npos);
}

// Gravity torques of two uniform rods and a point payload: checks masses, the centre of
// mass of each link and that positive shoulder torque lifts the arm.
TEST_F(SimulatedArmTest, HoldingTorqueAtRestEqualsTheGravityTorqueOfTheConfiguredMasses) {
  const DynamicsConfig& d = config_.dynamics;
  const double l2 = config_.upper_arm_m;
  const double l3 = config_.forearm_m;
  for (const JointArray& q : {config_.home, JointArray{0.7, 0.0, -0.3}, JointArray{-1.0, 1.8, -2.4}}) {
    SimulatedArm arm(plant_of(config_), q);
    const double c2 = std::cos(q[1]);
    const double c23 = std::cos(q[1] + q[2]);
    const double elbow = kGravity * (d.forearm_mass_kg * l3 / 2 + d.payload_mass_kg * l3) * c23;
    const double shoulder =
        kGravity * (d.upper_arm_mass_kg * l2 / 2 * c2 + (d.forearm_mass_kg + d.payload_mass_kg) * l2 * c2) +
        elbow;
    const JointArray tau = arm.applied_torque();
    EXPECT_NEAR(tau[0], 0.0, 1e-9);
    EXPECT_NEAR(tau[1], shoulder, 1e-9);
    EXPECT_NEAR(tau[2], elbow, 1e-9);
  }
}

TEST_F(SimulatedArmTest, ConstantCodeDrivesEachJointAtTheQuantisedVelocity) {
  for (std::size_t j = 0; j < kJoints; ++j) {
    for (const int32_t code : {3001, -4567}) {
      SimulatedArm arm(plant_of(config_), config_.home);
      rt::DacArray codes{0, 0, 0};
      codes[j] = code;
      arm.write_dac(codes);
      const double expected = code * config_.servo.rad_s_per_code();
      EXPECT_DOUBLE_EQ(arm.velocity_command()[j], expected);
      drive(arm, config_, codes, 0.6);  // past the integral's slow friction transient
      rt::CountArray before{};
      arm.read_counts(before);
      drive(arm, config_, codes, 0.1);
      rt::CountArray after{};
      arm.read_counts(after);
      // The shoulder's gravity torque changes as it moves, a ramp the PI loop follows with a
      // small lag; the other joints see constant loads.
      const double tolerance = j == 1 ? 0.01 : 0.003;
      EXPECT_NEAR(arm.true_velocity()[j] / expected, 1.0, tolerance) << "joint " << j << " code " << code;
      const double measured = static_cast<double>(after[j] - before[j]) * config_.servo.rad_per_count() / 0.1;
      EXPECT_NEAR(measured / expected, 1.0, tolerance) << "joint " << j << " code " << code;
      for (std::size_t k = 0; k < kJoints; ++k) {
        if (k != j) {
          EXPECT_LT(std::abs(arm.true_velocity()[k]), 0.01) << "joint " << k << " while driving " << j;
        }
      }
    }
  }
}

TEST_F(SimulatedArmTest, ZeroCommandHoldsPoseUnderGravity) {
  const double one_count = config_.servo.rad_per_count();
  for (const JointArray& q : {config_.home, JointArray{0.5, 0.0, -0.2}, JointArray{-2.0, -0.5, -1.0}}) {
    SimulatedArm arm(plant_of(config_), q);
    rt::CountArray start{};
    arm.read_counts(start);
    arm.write_dac({0, 0, 0});
    run(arm, config_, 2.0);
    rt::CountArray end{};
    arm.read_counts(end);
    EXPECT_EQ(end, start);
    for (std::size_t i = 0; i < kJoints; ++i) EXPECT_LT(std::abs(arm.true_position()[i] - q[i]), one_count);
  }
}

TEST_F(SimulatedArmTest, ZeroCommandAfterAMoveHoldsTheNewPose) {
  SimulatedArm arm(plant_of(config_), config_.home);
  drive(arm, config_, {4000, -6000, 5000}, 0.3);
  // Coulomb friction near standstill makes the last approach to the new equilibrium creep.
  drive(arm, config_, {0, 0, 0}, 3.0);
  const JointArray settled = arm.true_position();
  drive(arm, config_, {0, 0, 0}, 2.0);
  for (std::size_t i = 0; i < kJoints; ++i) {
    EXPECT_LT(std::abs(arm.true_position()[i] - settled[i]), config_.servo.rad_per_count()) << "joint " << i;
  }
}

TEST_F(SimulatedArmTest, TorqueNeverExceedsTheLimitOnAFullScaleStep) {
  for (const int32_t code : {32767, -32768}) {
    SimulatedArm arm(plant_of(config_), JointArray{0.0, 0.8, -1.4});
    JointArray peak{};
    for (int n = 0; n < 1600; ++n) {  // 0.4 s, checked after every substep
      arm.write_dac({code, code, code});
      arm.advance(substep_s(config_));
      for (std::size_t i = 0; i < kJoints; ++i) {
        const double tau = std::abs(arm.applied_torque()[i]);
        ASSERT_LE(tau, config_.dynamics.torque_limit_n_m[i] + 1e-12) << "joint " << i << " substep " << n;
        peak[i] = std::max(peak[i], tau);
      }
    }
    for (std::size_t i = 0; i < kJoints; ++i) {
      EXPECT_DOUBLE_EQ(peak[i], config_.dynamics.torque_limit_n_m[i]) << "joint " << i << " never saturated";
    }
  }
}

struct StepResponse {
  double rise_10_90_s = 0.0;
  double settle_5pct_s = 0.0;  // last time outside +-5 % of the command
  double settle_2pct_s = 0.0;
  double peak_ratio = 0.0;
};

// Velocity step of `code` on joint `j` from rest at home, sampled every substep for 0.5 s.
StepResponse velocity_step(const RobotConfig& config, std::size_t j, int32_t code) {
  SimulatedArm arm(plant_of(config), config.home);
  rt::DacArray codes{0, 0, 0};
  codes[j] = code;
  arm.write_dac(codes);
  const double command = arm.velocity_command()[j];
  const double dt = substep_s(config);
  StepResponse r;
  double t10 = -1.0;
  double t90 = -1.0;
  for (int n = 1; n <= 2000; ++n) {
    arm.write_dac(codes);
    arm.advance(dt);
    const double t = n * dt;
    const double ratio = arm.true_velocity()[j] / command;
    r.peak_ratio = std::max(r.peak_ratio, ratio);
    if (t10 < 0.0 && ratio >= 0.1) t10 = t;
    if (t90 < 0.0 && ratio >= 0.9) t90 = t;
    if (std::abs(ratio - 1.0) > 0.05) r.settle_5pct_s = t;
    if (std::abs(ratio - 1.0) > 0.02) r.settle_2pct_s = t;
  }
  r.rise_10_90_s = t90 - t10;
  return r;
}

// The amplifier's velocity loop is about first order with J/Kv ~ 7 ms (the armature
// dominates J); its integral adds a small, non-oscillating overshoot.
TEST_F(SimulatedArmTest, VelocityStepRisesFastAndSettlesWithoutRinging) {
  for (std::size_t j = 0; j < kJoints; ++j) {
    for (const int32_t code : {800, 8000}) {
      const StepResponse r = velocity_step(config_, j, code);
      const std::string label = "joint" + std::to_string(j) + "_code" + std::to_string(code);
      RecordProperty(label + "_rise_ms", std::to_string(r.rise_10_90_s * 1e3));
      RecordProperty(label + "_settle5_ms", std::to_string(r.settle_5pct_s * 1e3));
      EXPECT_LT(r.rise_10_90_s, 0.016) << label;
      EXPECT_LT(r.settle_5pct_s, 0.060) << label;
      EXPECT_LT(r.settle_2pct_s, 0.150) << label;
      EXPECT_LT(r.peak_ratio, 1.07) << label;
    }
  }
}

TEST_F(SimulatedArmTest, EncoderCountsAreQuantisedToOneCount) {
  const double one_count = 2.0 * std::numbers::pi / 819200.0;
  EXPECT_DOUBLE_EQ(config_.servo.rad_per_count(), one_count);
  SimulatedArm arm(plant_of(config_), config_.home);
  std::mt19937_64 rng(kSeed + 1);
  std::uniform_int_distribution<int64_t> count(-200000, 200000);
  for (int n = 0; n < 500; ++n) {
    const int64_t k = count(rng);
    for (const double fraction : {-0.4, 0.0, 0.4, 0.6}) {
      JointArray q = {(static_cast<double>(k) + fraction) * one_count, config_.home[1], config_.home[2]};
      arm.set_position(q);
      rt::CountArray counts{};
      arm.read_counts(counts);
      EXPECT_EQ(counts[0], fraction > 0.5 ? k + 1 : k) << "k " << k << " fraction " << fraction;
    }
  }
  arm.set_position({0.0, 0.0, config_.joints[2].max});
  rt::CountArray counts{};
  arm.read_counts(counts);
  EXPECT_EQ(counts[0], 0);
  EXPECT_EQ(counts[1], 0);
  EXPECT_EQ(counts[2], std::llround(config_.joints[2].max / one_count));
}

TEST_F(SimulatedArmTest, DacCodesAreClampedToTheConverterRange) {
  SimulatedArm arm(plant_of(config_), config_.home);
  arm.write_dac({40000, -40000, 1});
  EXPECT_DOUBLE_EQ(arm.velocity_command()[0], config_.servo.dac_full_scale_rad_s);
  EXPECT_DOUBLE_EQ(arm.velocity_command()[1], -config_.servo.dac_full_scale_rad_s);
  EXPECT_DOUBLE_EQ(arm.velocity_command()[2], config_.servo.dac_full_scale_rad_s / 32767.0);
}

TEST_F(SimulatedArmTest, OnePeriodRunsTheConfiguredSubsteps) {
  SimulatedArm whole(plant_of(config_), config_.home);
  SimulatedArm split(plant_of(config_), config_.home);
  for (int n = 0; n < 50; ++n) {
    whole.write_dac({5000, 5000, 5000});
    split.write_dac({5000, 5000, 5000});
    whole.advance(config_.control_period_s);
    for (int s = 0; s < config_.dynamics.physics_substeps; ++s) split.advance(substep_s(config_));
  }
  EXPECT_EQ(whole.true_position(), split.true_position());
  EXPECT_EQ(whole.true_velocity(), split.true_velocity());
  const JointArray before = whole.true_position();
  whole.advance(0.0);  // no time, no motion
  EXPECT_EQ(whole.true_position(), before);
}

// An estop between two periods (ServoInterface::write_dac_now): the period already
// integrated ahead is integrated again, the command changing at the first substep boundary at
// or after the instant it came, exactly as an arm whose command changed at that substep.
TEST_F(SimulatedArmTest, CommandBetweenPeriodsActsFromTheNextSubstepOfThePeriodItCameIn) {
  const int substeps = config_.dynamics.physics_substeps;
  ASSERT_GE(substeps, 2);
  const rt::DacArray moving{6000, -5000, 7000};
  const rt::DacArray zero{0, 0, 0};
  for (int k = 0; k <= substeps; ++k) {
    SimulatedArm now(plant_of(config_), config_.home);
    SimulatedArm reference(plant_of(config_), config_.home);
    drive(now, config_, moving, 0.2);
    drive(reference, config_, moving, 0.2);
    now.write_dac(moving);
    now.advance(config_.control_period_s);
    // Came 0.3 substep after substep k-1 began: substeps 0..k-1 keep the old command.
    const double since = k == 0 ? 0.0 : (k - 1 + 0.3) * substep_s(config_);
    now.write_dac_now(zero, since);
    reference.write_dac(moving);
    for (int s = 0; s < substeps; ++s) {
      if (s == k) reference.write_dac(zero);
      reference.advance(substep_s(config_));
    }
    EXPECT_EQ(now.true_position(), reference.true_position()) << "substep " << k;
    EXPECT_EQ(now.true_velocity(), reference.true_velocity()) << "substep " << k;
    EXPECT_EQ(now.velocity_command(), JointArray{}) << "substep " << k;
    // Both go on the same: a second write in the period waits for the next one.
    now.write_dac_now(zero, 0.0);
    now.advance(config_.control_period_s);
    reference.write_dac(zero);
    reference.advance(config_.control_period_s);
    EXPECT_EQ(now.true_position(), reference.true_position()) << "substep " << k;
  }
}

TEST_F(SimulatedArmTest, CommandBetweenPeriodsAfterThePeriodEndedActsFromTheNextPeriod) {
  SimulatedArm now(plant_of(config_), config_.home);
  SimulatedArm reference(plant_of(config_), config_.home);
  drive(now, config_, {6000, -5000, 7000}, 0.2);
  drive(reference, config_, {6000, -5000, 7000}, 0.2);
  const JointArray velocity = now.true_velocity();
  now.write_dac_now({0, 0, 0}, 1.5 * config_.control_period_s);  // the loop is late
  reference.write_dac({0, 0, 0});
  EXPECT_EQ(now.true_velocity(), velocity);  // what is integrated stays
  now.advance(config_.control_period_s);
  reference.advance(config_.control_period_s);
  EXPECT_EQ(now.true_position(), reference.true_position());
  // A fresh arm has no period to integrate again.
  SimulatedArm fresh(plant_of(config_), config_.home);
  fresh.write_dac_now({3000, 0, 0}, 0.0);
  EXPECT_EQ(fresh.true_position(), SimulatedArm(plant_of(config_), config_.home).true_position());
  EXPECT_GT(fresh.velocity_command()[0], 0.0);
}

TEST_F(SimulatedArmTest, ReadWriteAndAdvanceDoNotAllocate) {
  ASSERT_TRUE(g_mujoco_hooks);
  SimulatedArm arm(plant_of(config_), config_.home);
  rt::ServoInterface& servo = arm;
  rt::CountArray counts{};
  servo.read_counts(counts);
  servo.write_dac({1000, -1000, 1000});
  servo.advance(config_.control_period_s);
  const long before = g_allocations.load();
  for (int n = 0; n < 3000; ++n) {
    servo.read_counts(counts);
    servo.write_dac({static_cast<int32_t>(n * 7 % 30000), -9000, static_cast<int32_t>(32767 - n)});
    servo.advance(config_.control_period_s);
    if (n % 100 == 0) servo.write_dac_now({0, 0, 0}, 0.4 * config_.control_period_s);
  }
  EXPECT_EQ(g_allocations.load(), before);
  EXPECT_EQ(arm.command_timeouts(), 0u);  // a write every period never times out
  // The counters do see MuJoCo's allocations: building an arm goes through them.
  { SimulatedArm other(plant_of(config_), config_.home); }
  EXPECT_GT(g_allocations.load(), before);
}

// The controller stops writing (it died or wedged): the amplifiers act on the last command
// for servo.command_timeout_periods, then on zero, and the arm brakes to rest and holds.
TEST_F(SimulatedArmTest, CommandNotRefreshedForMoreThanTheTimeoutCountsAsZeroAndTheArmStops) {
  const int timeout = config_.servo.command_timeout_periods;
  ASSERT_EQ(timeout, 20);  // the shipped robot.json
  const double period_s = config_.control_period_s;
  SimulatedArm arm(plant_of(config_), config_.home);
  const rt::DacArray codes{3000, -3000, 3000};
  drive(arm, config_, codes, 0.3);
  for (std::size_t i = 0; i < kJoints; ++i) ASSERT_GT(std::abs(arm.true_velocity()[i]), 0.1) << "joint " << i;
  arm.write_dac(codes);  // the last command
  const JointArray command = arm.velocity_command();
  for (int n = 1; n <= timeout; ++n) {
    arm.advance(period_s);
    ASSERT_EQ(arm.velocity_command(), command) << "period " << n;
  }
  EXPECT_FALSE(arm.command_lost());
  EXPECT_EQ(arm.command_timeouts(), 0u);
  arm.advance(period_s);
  EXPECT_EQ(arm.velocity_command(), JointArray{});
  EXPECT_TRUE(arm.command_lost());
  EXPECT_EQ(arm.command_timeouts(), 1u);
  const JointArray lost_at = arm.true_position();

  run(arm, config_, 0.1);  // the velocity loop's time constant is ~7 ms
  for (std::size_t i = 0; i < kJoints; ++i) {
    EXPECT_LT(std::abs(arm.true_velocity()[i]), 1e-3) << "joint " << i;
    EXPECT_LT(std::abs(arm.true_position()[i] - lost_at[i]), 0.005) << "joint " << i << " coasted";
  }
  run(arm, config_, 3.0);  // Coulomb friction makes the last approach creep
  const JointArray settled = arm.true_position();
  run(arm, config_, 2.0);
  for (std::size_t i = 0; i < kJoints; ++i) {
    EXPECT_LT(std::abs(arm.true_position()[i] - settled[i]), config_.servo.rad_per_count()) << "joint " << i;
  }
  EXPECT_EQ(arm.command_timeouts(), 1u);
}

TEST_F(SimulatedArmTest, FreshCommandAfterATimeoutResumesMotion) {
  SimulatedArm arm(plant_of(config_), config_.home);
  run(arm, config_, 0.1);
  EXPECT_TRUE(arm.command_lost());  // never commanded: zero, but no timeout of a live stream
  EXPECT_EQ(arm.command_timeouts(), 0u);
  const rt::DacArray codes{3000, 3000, -3000};
  arm.write_dac(codes);
  run(arm, config_, 0.5);
  ASSERT_EQ(arm.command_timeouts(), 1u);
  drive(arm, config_, codes, 0.6);
  EXPECT_FALSE(arm.command_lost());
  for (std::size_t i = 0; i < kJoints; ++i) {
    const double expected = codes[i] * config_.servo.rad_s_per_code();
    EXPECT_DOUBLE_EQ(arm.velocity_command()[i], expected);
    EXPECT_NEAR(arm.true_velocity()[i] / expected, 1.0, 0.01) << "joint " << i;
  }
  EXPECT_EQ(arm.command_timeouts(), 1u);
}

TEST_F(SimulatedArmTest, CommandTimeoutCountsSubstepsOfAPeriodExactly) {
  RobotConfig config = config_;
  config.servo.command_timeout_periods = 3;
  SimulatedArm arm(plant_of(config), config.home);
  arm.write_dac({2000, 2000, 2000});
  for (int n = 0; n < 3 * config.dynamics.physics_substeps; ++n) arm.advance(substep_s(config));
  EXPECT_FALSE(arm.command_lost());
  arm.advance(substep_s(config));
  EXPECT_TRUE(arm.command_lost());
}

TEST_F(SimulatedArmTest, PoseOutsideTheRangesIsRejected) {
  JointArray q = config_.home;
  q[2] = 0.1;  // elbow down is outside the elbow-up range
  EXPECT_THROW(SimulatedArm(plant_of(config_), q), Error);
  SimulatedArm arm(plant_of(config_), config_.home);
  EXPECT_THROW(arm.set_position(q), Error);
  EXPECT_EQ(arm.true_position(), config_.home);
}

TEST_F(SimulatedArmTest, MujocoWarningsAndErrorsAreCountedNeverPrinted) {
  // MuJoCo's default handlers print (a warning from inside mj_step would print on the
  // real-time thread) and exit the process on an error.
  SimulatedArm arm(plant_of(config_), config_.home);
  const MujocoDiagnostics before = mujoco_diagnostics();
  testing::internal::CaptureStdout();
  testing::internal::CaptureStderr();
  mju_warning("unit test warning");
  mju_error("unit test error");
  const std::string printed = testing::internal::GetCapturedStdout() + testing::internal::GetCapturedStderr();
  const MujocoDiagnostics after = mujoco_diagnostics();
  EXPECT_EQ(after.warnings, before.warnings + 1);
  EXPECT_EQ(after.errors, before.errors + 1);
  EXPECT_EQ(after.last_message, "error: unit test error");
  EXPECT_EQ(printed, "");
}

}  // namespace
}  // namespace telerobot::arm
