// A motion starts wherever the arm is: exactly at its first waypoint (no approach), within a
// micrometre of it, or elsewhere (an approach first), in high mode and in both low-level
// policies, and runs to its end.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

#include "telerobot/control/lockstep.hpp"
#include "telerobot/wire/json_io.hpp"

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
    options_.motion_info_codec = wire::motion_info_codec();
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

TEST_F(MotionStart, ApproachMovesAtNoMoreThanTheAssignedSpeedAndIsReportedApart) {
  control::LockstepSystem system(robot(), options_, robot().home);
  // From home to the paper's first waypoint: about 12 cm away.
  planner::MotionRequest r = high_to(kStart, {0.318, 0.067, 0.255});
  r.velocity_m_s = 0.03;
  const auto plan = system.engine().plan(r, system.engine().hold_position());
  ASSERT_GT(plan.approach.size(), 1u);
  double planned_peak = 0.0;
  for (std::size_t k = 1; k < plan.approach.size(); ++k)
    planned_peak =
        std::max(planned_peak, (plan.approach.x[k] - plan.approach.x[k - 1]).norm() / plan.approach.period_s);
  EXPECT_LE(planned_peak, 0.03 * 1.001) << "planned approach speed";
  EXPECT_GT(planned_peak, 0.03 * 0.8) << "not needlessly slow";

  const auto info = system.run(r, 120.0);
  ASSERT_EQ(info.status, control::MotionStatus::done) << info.message;
  const auto& s = *info.summary;
  EXPECT_GT(s.approach_duration_s, 1.0);
  EXPECT_LE(s.approach_peak_speed_m_s, 0.03 * 1.03) << "measured approach speed";
  EXPECT_GT(s.approach_peak_speed_m_s, 0.03 * 0.7);
  EXPECT_LE(s.peak_speed_m_s, 0.03 * 1.01);
}

TEST_F(MotionStart, ProgressComesFromTheLoopIsMonotonicAndReachesOneOnlyAtTheEnd) {
  // High mode counts samples; low mode counts its increments done (4 here).
  for (const auto& [request, last_before_done, announced] :
       {std::tuple{high_to(kStart, {0.318, 0.067, 0.255}), 0.99, std::size_t{10}},
        std::tuple{low(planner::Policy::blend), 0.75, std::size_t{3}}}) {
    control::LockstepSystem system(robot(), options_, robot().home);
    std::vector<double> seen, events;
    bool done_seen = false;
    const auto info = system.run(request, 120.0, [&](const control::PumpOutput& out) {
      const auto& motions = system.engine().motions();
      if (motions.empty()) return;
      const auto& m = motions.back();
      if (m.status == control::MotionStatus::done) done_seen = true;
      if (!done_seen) seen.push_back(m.progress);
      for (const auto& e : out.events)
        if (e.event == "progress") events.push_back(*e.progress);
    });
    ASSERT_EQ(info.status, control::MotionStatus::done);
    EXPECT_DOUBLE_EQ(info.progress, 1.0);
    ASSERT_FALSE(seen.empty());
    EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end())) << "monotonic";
    EXPECT_LT(seen.back(), 1.0) << "1 only once done";
    EXPECT_GE(seen.back(), last_before_done);
    EXPECT_EQ(seen.front(), 0.0) << "nothing during the approach";
    EXPECT_GE(events.size(), announced) << "announced to observers";
    EXPECT_TRUE(std::is_sorted(events.begin(), events.end()));
  }
}

TEST_F(MotionStart, ALiveIncrementToWhereTheArmStandsIsDoneAndItsSessionEnds) {
  // Found while testing issue 8: such an increment was never reported done, and a client
  // waiting for it (telerobotctl, the console's jog) waited for ever.
  control::LockstepSystem system(robot(), options_, robot().home);
  const Vec3 here = system.engine().kinematics().forward(system.engine().hold_position());
  for (int k = 0; k < 5; ++k) system.step();
  control::Increment inc;
  inc.seq = 1;
  inc.position = here;
  inc.velocity_m_s = 0.05;
  inc.policy = planner::Policy::blend;
  system.engine().submit_increment(inc);
  bool done = false;
  for (int k = 0; k < 100 && !done; ++k) {
    control::PumpOutput out;
    system.step(&out);
    for (const auto& e : out.events) done = done || (e.event == "increment_done" && e.seq == 1u);
  }
  EXPECT_TRUE(done) << "increment_done within 100 cycles";
  const double close_s = options_.live_idle_close_s + 1.0;
  for (int k = 0; k < static_cast<int>(close_s / system.period_s()) && system.engine().busy(); ++k)
    system.step();
  EXPECT_FALSE(system.engine().busy()) << "the session closed";
  ASSERT_FALSE(system.engine().motions().empty());
  EXPECT_EQ(system.engine().motions().back().status, control::MotionStatus::done);
}
