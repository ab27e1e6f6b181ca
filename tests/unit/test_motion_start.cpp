// A motion starts wherever the arm is: exactly at its first waypoint (no approach), within a
// micrometre of it, or elsewhere (an approach first), in high mode and in both low-level
// policies, and runs to its end.
#include <gtest/gtest.h>

#include <filesystem>

#include "telerobot/control/json_io.hpp"
#include "telerobot/control/lockstep.hpp"

using namespace telerobot;
namespace fs = std::filesystem;
using arm::Vec3;

namespace {

arm::RobotConfig robot() {
  return arm::RobotConfig::load(TELEROBOT_SOURCE_DIR "/config/robot.json");
}

const Vec3 kStart{0.227, 0.034, 0.360};
const std::vector<Vec3> kLow{kStart, {0.247, 0.034, 0.360}, {0.247, 0.054, 0.350}};

planner::MotionRequest high_to(const Vec3& from, const Vec3& to) {
  planner::MotionRequest r;
  r.mode = planner::Mode::high;
  r.waypoints = {from, to};
  r.velocity_m_s = 0.05;
  return r;
}

planner::MotionRequest low(planner::Policy policy) {
  planner::MotionRequest r;
  r.mode = planner::Mode::low;
  r.waypoints = kLow;
  r.velocity_m_s = 0.05;
  r.increment_m = 0.01;
  r.policy = policy;
  return r;
}

class MotionStart : public ::testing::TestWithParam<std::tuple<planner::Policy, double>> {
 protected:
  void SetUp() override {
    options_.records_dir = fs::temp_directory_path() / ("telerobot-test-start-" + std::to_string(::getpid()));
    fs::remove_all(options_.records_dir);
  }
  void TearDown() override { fs::remove_all(options_.records_dir); }
  control::EngineOptions options_;
};

}  // namespace

TEST_P(MotionStart, LowLevelMotionRunsFromTheArmsPositionAtOrNearItsFirstWaypoint) {
  const auto [policy, offset_m] = GetParam();
  control::LockstepSystem system(robot(), options_, robot().home);
  // Bring the arm to the first waypoint (or `offset_m` beside it) with a high-level motion.
  const Vec3 rest = kStart + Vec3(offset_m, 0.0, 0.0);
  const auto here = system.engine().kinematics().forward(system.engine().hold_position());
  const auto first = system.run(high_to(here, rest), 60.0);
  ASSERT_EQ(first.status, control::MotionStatus::done) << first.message;
  const Vec3 at = system.engine().kinematics().forward(system.engine().hold_position());
  ASSERT_LT((at - rest).norm(), 1e-9);

  const auto second = system.run(low(policy), 60.0);
  ASSERT_EQ(second.status, control::MotionStatus::done) << second.message;
  ASSERT_TRUE(second.summary.has_value());
  EXPECT_EQ(second.summary->increments, (std::vector<int>{2, 2}));
  EXPECT_DOUBLE_EQ(second.progress, 1.0);
  const Vec3 end = system.engine().kinematics().forward(system.arm().true_position());
  EXPECT_LT((end - kLow.back()).norm(), 1e-4) << "the arm ends at the last waypoint";
}

INSTANTIATE_TEST_SUITE_P(BothPoliciesAtAndNearTheStart, MotionStart,
                         ::testing::Combine(::testing::Values(planner::Policy::move_and_wait,
                                                              planner::Policy::blend),
                                            ::testing::Values(0.0, 2e-7, 9e-7, 1.1e-6, 0.01)));

TEST_F(MotionStart, HighLevelMotionRunsFromExactlyItsFirstWaypoint) {
  control::LockstepSystem system(robot(), options_, robot().home);
  const auto here = system.engine().kinematics().forward(system.engine().hold_position());
  ASSERT_EQ(system.run(high_to(here, kStart), 60.0).status, control::MotionStatus::done);
  const auto again = system.run(high_to(kStart, kLow[1]), 60.0);
  EXPECT_EQ(again.status, control::MotionStatus::done) << again.message;
}
