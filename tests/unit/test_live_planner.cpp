// Low-level supervisory control: live increments in both policies.
#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "telerobot/error.hpp"
#include "telerobot/planner/live_planner.hpp"
#include "telerobot/planner/planners.hpp"

using namespace telerobot;
using namespace telerobot::planner;

namespace {
struct Fixture {
  Fixture() : config(arm::RobotConfig::load(TELEROBOT_SOURCE_DIR "/config/robot.json")), kin(config) {}
  arm::RobotConfig config;
  arm::Kinematics kin;
};

double along(const Vec3& p, const Vec3& origin, const Vec3& dir) {
  return (p - origin).dot(dir);
}
}  // namespace

TEST(LivePlanner, BlendNeverPassesTheLastIncrementReceivedAndRestsThereWithinLimits) {
  Fixture f;
  const JointLimits limits = robot_limits(f.config);
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> gap(50, 900);  // cycles between arrivals
  const Vec3 origin(0.227, 0.034, 0.360);
  const Vec3 dir = Vec3(0.318 - 0.227, 0.067 - 0.034, 0.255 - 0.360).normalized();
  LivePlanner live(f.kin, limits, 0.001);
  live.reset(f.kin.inverse(origin).q);
  Trajectory t;
  t.period_s = 0.001;
  std::vector<LiveSample> out;
  double last_target = 0.0;
  uint64_t seq = 0;
  for (int round = 0; round < 20; ++round) {
    last_target += 0.01;
    live.add(++seq, origin + dir * last_target, 0.02, false);
    const int cycles = gap(rng);
    for (int k = 0; k < cycles; ++k) {
      out.clear();
      live.commit(1, out);
      for (const auto& s : out) {
        ASSERT_LE(along(s.x, origin, dir), last_target + 1e-9) << "passed increment " << seq;
        t.q.push_back(s.q);
        t.x.push_back(s.x);
      }
    }
  }
  while (live.commit(1, out) > 0) {
  }
  EXPECT_TRUE(live.at_rest());
  EXPECT_LT((live.position() - (origin + dir * last_target)).norm(), 1e-9);
  const LimitReport report = check_limits(t, limits);
  EXPECT_LE(report.peak_acceleration_ratio, 1.0);
  EXPECT_LE(report.peak_velocity_ratio, 1.0);
}

TEST(LivePlanner, BlendKeepsMovingWhileIncrementsArriveInTime) {
  Fixture f;
  LivePlanner live(f.kin, robot_limits(f.config), 0.001);
  const Vec3 origin(0.227, 0.034, 0.360), step(0.0, 0.0, -0.01);
  live.reset(f.kin.inverse(origin).q);
  std::vector<LiveSample> out;
  live.add(1, origin + step, 0.02, false);
  for (uint64_t seq = 2; seq <= 10; ++seq) {
    for (int k = 0; k < 350; ++k) live.commit(1, out);  // 350 ms between arrivals, 500 ms per increment
    live.add(seq, origin + step * static_cast<double>(seq), 0.02, false);
  }
  while (live.commit(1, out) > 0) {
  }
  // Speed never drops to zero between the start and the final deceleration.
  const std::size_t n = out.size();
  for (std::size_t k = 40; k + 40 < n; ++k) {
    ASSERT_GT((out[k + 1].x - out[k].x).norm() / 0.001, 0.019) << "stopped at sample " << k << " of " << n;
  }
}

TEST(LivePlanner, MoveAndWaitComesToRestAtEveryIncrement) {
  Fixture f;
  LivePlanner live(f.kin, robot_limits(f.config), 0.001);
  const Vec3 origin(0.227, 0.034, 0.360), step(0.01, 0.0, 0.0);
  live.reset(f.kin.inverse(origin).q);
  std::vector<LiveSample> out;
  for (uint64_t seq = 1; seq <= 3; ++seq) live.add(seq, origin + step * static_cast<double>(seq), 0.02, true);
  while (live.commit(1, out) > 0) {
  }
  const auto reached = live.take_reached();
  ASSERT_EQ(reached.size(), 3u);
  for (const auto& r : reached) {
    const Vec3 target = origin + step * static_cast<double>(r.seq);
    EXPECT_LT((out[r.sample].x - target).norm(), 1e-6) << "increment " << r.seq;
    // At rest there: the steps into and out of the target are a tiny fraction of a cruising
    // step (20 µm per cycle at 0.02 m/s).
    EXPECT_LT((out[r.sample].x - out[r.sample - 1].x).norm(), 2e-6) << "increment " << r.seq;
    if (r.sample + 1 < out.size()) {
      EXPECT_LT((out[r.sample + 1].x - out[r.sample].x).norm(), 2e-6) << "increment " << r.seq;
    }
  }
}

TEST(LivePlanner, RefusesAnIncrementOutsideTheWorkspaceAndKeepsTheQueue) {
  Fixture f;
  LivePlanner live(f.kin, robot_limits(f.config), 0.001);
  const Vec3 origin(0.227, 0.034, 0.360);
  live.reset(f.kin.inverse(origin).q);
  live.add(1, origin + Vec3(0.01, 0, 0), 0.02, false);
  EXPECT_THROW(live.add(2, Vec3(0.7, 0.0, 0.3), 0.02, false), Error);
  EXPECT_EQ(live.queued(), 1u);
}

// A long queue (what an operator with a long round trip keeps in flight) is planned a bounded
// look-ahead at a time, so a replan costs the same with 13 or 200 targets queued, and the
// motion is the one planned over the whole queue.
TEST(LivePlanner, ALongQueueIsPlannedAheadInPiecesAndMovesAsIfPlannedWhole) {
  Fixture f;
  const JointLimits limits = robot_limits(f.config);
  const Vec3 origin(0.227, 0.034, 0.360);
  LivePlanner bounded(f.kin, limits, 0.001), whole(f.kin, limits, 0.001, 0.0);
  std::vector<Vec3> targets;
  for (int k = 1; k <= 40; ++k) targets.push_back(origin + Vec3(0.0, 0.0, -0.005 * k));  // 20 cm down
  for (int k = 1; k <= 40; ++k)
    targets.push_back(targets[39] + Vec3(0.0, 0.003 * k, 0.0));  // a corner, 12 cm
  for (LivePlanner* p : {&bounded, &whole}) {
    p->reset(f.kin.inverse(origin).q);
    uint64_t seq = 0;
    for (const Vec3& t : targets) p->add(++seq, t, 0.03, false);
  }
  std::vector<LiveSample> a, b;
  std::size_t most_planned = 0;
  while (bounded.commit(1, a) > 0) most_planned = std::max(most_planned, bounded.planned());
  while (whole.commit(1, b) > 0) {
  }
  // About 2 s of the queue: 13 targets of 5 mm or 21 of 3 mm at 0.03 m/s, of the 80.
  EXPECT_LE(most_planned, 21u) << "the plan covers about 2 s of the queue, not all of it";
  EXPECT_GT(bounded.replans(), 5u);
  EXPECT_TRUE(bounded.at_rest());
  EXPECT_LT((bounded.position() - targets.back()).norm(), 1e-9);
  ASSERT_NEAR(static_cast<double>(a.size()), static_cast<double>(b.size()), 2.0) << "the same duration";
  double worst = 0.0;
  for (std::size_t k = 0; k < std::min(a.size(), b.size()); ++k)
    worst = std::max(worst, (a[k].x - b[k].x).norm());
  EXPECT_LT(worst, 2e-5) << "the same motion, sample by sample";
  std::printf(
      "bounded look-ahead: %zu samples (whole queue %zu), %llu plans, at most %zu targets each, %.2f um "
      "apart at worst\n",
      a.size(), b.size(), static_cast<unsigned long long>(bounded.replans()), most_planned, worst * 1e6);
  Trajectory t;
  t.period_s = 0.001;
  for (const auto& s : a) {
    t.q.push_back(s.q);
    t.x.push_back(s.x);
  }
  const LimitReport report = check_limits(t, limits);
  EXPECT_LE(report.peak_acceleration_ratio, 1.0);
  EXPECT_LE(report.peak_velocity_ratio, 1.0);
}
