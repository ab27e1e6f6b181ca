// The high-level planner over many seeded random waypoint sets: every sample within the
// joint limits, every corner within its allowance, the assigned speed never exceeded; and
// the refusals name what is wrong.
#include <gtest/gtest.h>

#include <random>

#include "telerobot/error.hpp"
#include "telerobot/planner/planners.hpp"

using namespace telerobot;
using namespace telerobot::planner;

namespace {

arm::RobotConfig robot() {
  return arm::RobotConfig::load(TELEROBOT_SOURCE_DIR "/config/robot.json");
}

const std::vector<Vec3> kPaperPath{
    {0.227, 0.034, 0.360}, {0.318, 0.067, 0.255}, {0.280, -0.100, 0.300}, {0.227, 0.034, 0.360}};

// A point comfortably inside the workspace, away from the singular poses.
Vec3 random_point(std::mt19937& rng) {
  std::uniform_real_distribution<double> radius(0.2, 0.42), angle(-1.2, 1.2), height(0.12, 0.5);
  for (;;) {
    const double r = radius(rng), a = angle(rng);
    const Vec3 p(r * std::cos(a), r * std::sin(a), height(rng));
    const double d = std::hypot(r, p.z() - 0.25);
    if (d > 0.12 && d < 0.45) return p;
  }
}

}  // namespace

TEST(HighLevelPlanner, MeetsJointLimitsAllowanceAndAssignedSpeedOnRandomWaypointSets) {
  const auto config = robot();
  const arm::Kinematics kin(config);
  std::mt19937 rng(20261214);
  std::uniform_real_distribution<double> speed(0.01, 0.25), allowance(0.0005, 0.01);
  std::uniform_int_distribution<int> count(2, 6);
  int planned = 0;
  for (int trial = 0; trial < 150; ++trial) {
    MotionRequest request;
    request.velocity_m_s = speed(rng);
    request.allowance_m = allowance(rng);
    const int n = count(rng);
    for (int i = 0; i < n; ++i) request.waypoints.push_back(random_point(rng));
    Trajectory t;
    try {
      t = plan_high_level(kin, request);
    } catch (const Error& e) {
      // A straight leg between two good points can still cross a bad region; the refusal
      // must then say which leg.
      EXPECT_EQ(e.kind(), ErrorKind::unprocessable) << e.what();
      if (std::getenv("TELEROBOT_VERBOSE")) std::printf("refused: %s\n", e.what());
      EXPECT_NE(std::string(e.what()).find("waypoint"), std::string::npos) << e.what();
      continue;
    }
    ++planned;
    const LimitReport report = check_limits(t, request_limits(config, request));
    EXPECT_LE(report.peak_velocity_ratio, 1.0) << "trial " << trial;
    EXPECT_LE(report.peak_acceleration_ratio, 1.0) << "trial " << trial;
    // Measure each corner's deviation on the path geometry itself, every micrometre.
    const RoundedPath geometry =
        make_rounded_path(request.waypoints, request.allowance_m, request.velocity_m_s);
    ASSERT_EQ(geometry.corners.size(), t.corners.size());
    for (std::size_t c = 0; c < t.corners.size(); ++c) {
      double nearest = 1e9;
      for (double s = 0.0; s <= geometry.path.length(); s += 1e-6) {
        nearest = std::min(nearest, (geometry.path.at(s).p - t.corners[c]).norm());
      }
      EXPECT_LE(nearest, request.allowance_m) << "trial " << trial << " corner " << c;
      EXPECT_NEAR(nearest, t.corner_deviation_m[c], 1e-8) << "trial " << trial << " corner " << c;
    }
    for (std::size_t k = 0; k + 1 < t.x.size(); ++k) {
      ASSERT_LE((t.x[k + 1] - t.x[k]).norm() / t.period_s, request.velocity_m_s * (1 + 1e-9))
          << "trial " << trial;
    }
    EXPECT_LT((t.x.front() - request.waypoints.front()).norm(), 1e-9);
    EXPECT_LT((t.x.back() - request.waypoints.back()).norm(), 1e-9);
    for (std::size_t k = 0; k < t.q.size(); ++k) ASSERT_TRUE(kin.within_limits(t.q[k]));
    // The joints the loop will drive put the tool on the planned point: every sample's
    // joints against the point's own inverse kinematics, and forward kinematics back.
    double worst_rad = 0.0, worst_m = 0.0;
    for (std::size_t k = 0; k < t.q.size(); ++k) {
      const arm::IkResult ik = kin.inverse(t.x[k]);
      ASSERT_EQ(ik.status, arm::IkStatus::ok) << ik.message;
      for (std::size_t i = 0; i < 3; ++i) worst_rad = std::max(worst_rad, std::abs(t.q[k][i] - ik.q[i]));
      worst_m = std::max(worst_m, (kin.forward(t.q[k]) - t.x[k]).norm());
    }
    if (std::getenv("TELEROBOT_VERBOSE"))
      std::printf("trial %d: joints off by %.3g rad, tool by %.3g m\n", trial, worst_rad, worst_m);
    EXPECT_LT(worst_rad, 1e-8) << "trial " << trial;  // at most 1.7e-9 here when written
    EXPECT_LT(worst_m, 1e-9) << "trial " << trial;    // at most 4.6e-10
  }
  EXPECT_GT(planned, 100);
}

TEST(HighLevelPlanner, PaperPathCruisesAtTheAssignedSpeedAndRoundsBothCorners) {
  const arm::Kinematics kin(robot());
  MotionRequest request;
  request.waypoints = kPaperPath;
  request.velocity_m_s = 0.03;
  request.allowance_m = 0.002;
  const Trajectory t = plan_high_level(kin, request);
  EXPECT_EQ(t.corners.size(), 2u);
  EXPECT_LE(t.duration_s(), 16.0);
  EXPECT_GT(t.duration_s(), 0.47 / 0.03);
  for (double d : t.corner_deviation_m) EXPECT_NEAR(d, 0.002, 1e-5);
  double worst_m = 0.0;
  for (std::size_t k = 0; k < t.q.size(); ++k)
    worst_m = std::max(worst_m, (kin.forward(t.q[k]) - t.x[k]).norm());
  EXPECT_LT(worst_m, 1e-9);
}

TEST(HighLevelPlanner, RefusesAnUnreachableWaypointNamingIt) {
  const arm::Kinematics kin(robot());
  MotionRequest request;
  request.waypoints = {kPaperPath[0], {0.9, 0.0, 0.3}};
  try {
    plan_high_level(kin, request);
    FAIL() << "planned an unreachable waypoint";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), "unreachable_waypoint");
    EXPECT_NE(std::string(e.what()).find("waypoint 2"), std::string::npos) << e.what();
  }
}

TEST(HighLevelPlanner, RefusesAnAssignedSpeedTheJointsCannotReachNamingTheLegAndJoint) {
  const arm::Kinematics kin(robot());
  MotionRequest request;
  request.waypoints = kPaperPath;
  request.velocity_m_s = 0.5;
  try {
    plan_high_level(kin, request);
    FAIL() << "accepted 0.5 m/s";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), "limits_violated");
    EXPECT_NE(std::string(e.what()).find("joint"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("waypoint 1 to waypoint 2"), std::string::npos) << e.what();
  }
}

TEST(HighLevelPlanner, TighterAccelerationLimitsGiveGentlerTrajectories) {
  const auto config = robot();
  const arm::Kinematics kin(config);
  MotionRequest request;
  request.waypoints = kPaperPath;
  request.velocity_m_s = 0.2;
  request.joint_acceleration_limit = JointArray{1.0, 1.0, 1.0};
  const Trajectory t = plan_high_level(kin, request);
  const LimitReport report = check_limits(t, robot_limits(config));
  EXPECT_LE(report.peak_acceleration_ratio, 0.2 + 1e-6);
}

// What plan_high_level checks every sample with, on top of the grid's inverse kinematics: a
// joint outside its range between two grid points.
TEST(HighLevelPlanner, TheRangeCheckFindsTheFirstSampleOutsideAJointRangeBeyondItsTolerance) {
  const auto config = robot();
  const arm::Kinematics kin(config);
  MotionRequest request;
  request.waypoints = kPaperPath;
  request.velocity_m_s = 0.1;
  Trajectory t = plan_high_level(kin, request);
  ASSERT_GT(t.size(), 100u);
  EXPECT_FALSE(first_outside_range(t, config, 1e-8).has_value());  // a planned path is inside
  // check_limits's extremes, which tell plan_high_level whether to look.
  const JointLimits limits = robot_limits(config);
  LimitReport report = check_limits(t, limits);
  for (std::size_t i = 0; i < 3; ++i) {
    double lo = t.q[0][i], hi = t.q[0][i];
    for (const auto& q : t.q) lo = std::min(lo, q[i]), hi = std::max(hi, q[i]);
    EXPECT_EQ(report.q_min[i], lo);
    EXPECT_EQ(report.q_max[i], hi);
  }
  EXPECT_FALSE(report.has_nan);
  const double max = config.joints[1].max;
  t.q[70][1] = max + 1e-9;  // within the tolerance
  EXPECT_FALSE(first_outside_range(t, config, 1e-8).has_value());
  t.q[80][2] = config.joints[2].min - 2e-6;
  t.q[90][1] = max + 1e-6;
  auto out = first_outside_range(t, config, 1e-8);
  ASSERT_TRUE(out.has_value());
  EXPECT_EQ(out->sample, 80u);
  EXPECT_EQ(out->joint, 2u);
  EXPECT_NEAR(out->excess_rad, 2e-6, 1e-12);
  t.q[80][2] = config.joints[2].min;
  out = first_outside_range(t, config, 1e-8);
  ASSERT_TRUE(out.has_value());
  EXPECT_EQ(out->sample, 90u);
  EXPECT_EQ(check_limits(t, limits).q_max[1], max + 1e-6);
  t.q[90][1] = std::nan("");
  EXPECT_EQ(first_outside_range(t, config, 1e-8)->sample, 90u);
  EXPECT_TRUE(check_limits(t, limits).has_nan);
}

TEST(Increments, PaperPathGives14And17And15IncrementsOf1cm) {
  const Increments inc = split_into_increments(kPaperPath, 0.01);
  EXPECT_EQ(inc.per_leg, (std::vector<int>{14, 17, 15}));
  EXPECT_EQ(inc.points.size(), 46u);
  EXPECT_LT((inc.points.back() - kPaperPath.back()).norm(), 1e-12);
}

TEST(Increments, ThePapersQ3CannotBeTheLowLevelPathItsCountsDescribe) {
  // The paper lists Q3 = (0.280, 0.034, 0.360) but reports 17 and 15 increments after Q2;
  // those counts belong to P3 = (0.280, -0.100, 0.300) (legs of 17.7 cm and 15.6 cm).
  const std::vector<Vec3> q_path{kPaperPath[0], kPaperPath[1], {0.280, 0.034, 0.360}, kPaperPath[0]};
  EXPECT_EQ(split_into_increments(q_path, 0.01).per_leg, (std::vector<int>{14, 11, 5}));
}

TEST(JointMove, ArrivesTogetherWithinHalfTheLimits) {
  const auto config = robot();
  const arm::Kinematics kin(config);
  const Trajectory t = plan_joint_move(kin, config.home, {0.3, 1.2, -2.0});
  const LimitReport report = check_limits(t, robot_limits(config));
  EXPECT_LE(report.peak_velocity_ratio, 0.5 + 1e-6);
  EXPECT_LE(report.peak_acceleration_ratio, 0.5 + 0.01);
  EXPECT_NEAR(t.q.back()[2], -2.0, 1e-12);
}

TEST(JointMove, EverySamplesToolPointIsWhereItsJointsPutTheTool) {
  const auto config = robot();
  const arm::Kinematics kin(config);
  // Short and long moves, the longest across most of every joint's range.
  JointArray lo{}, hi{};
  for (std::size_t i = 0; i < 3; ++i) {
    lo[i] = config.joints[i].min + 0.1;
    hi[i] = config.joints[i].max - 0.1;
  }
  for (const auto& [from, to] : std::vector<std::pair<JointArray, JointArray>>{
           {config.home, {0.3, 1.2, -2.0}}, {config.home, {0.01, 0.0, 0.02}}, {lo, hi}, {hi, lo}}) {
    const Trajectory t = plan_joint_move(kin, from, to, 0.5, 0.1);
    ASSERT_GT(t.q.size(), 2u);
    double worst_m = 0.0;
    for (std::size_t k = 0; k < t.q.size(); ++k)
      worst_m = std::max(worst_m, (kin.forward(t.q[k]) - t.x[k]).norm());
    if (std::getenv("TELEROBOT_VERBOSE")) std::printf("joint move: tool points off by %.3g m\n", worst_m);
    EXPECT_LT(worst_m, 1e-10);  // at most 2e-11 when written
    EXPECT_EQ(t.x.front(), kin.forward(from));
    EXPECT_EQ(t.x.back(), kin.forward(t.q.back()));
  }
}
