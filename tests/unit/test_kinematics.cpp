// Kinematics of the 3-joint arm: seeded randomized property tests plus the paper's points.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "telerobot/arm/kinematics.hpp"
#include "telerobot/error.hpp"

namespace telerobot::arm {
namespace {

constexpr uint32_t kSeed = 20040426;

RobotConfig shipped_config() {
  return RobotConfig::load(TELEROBOT_SOURCE_DIR "/config/robot.json");
}

JointArray random_joints(const RobotConfig& config, std::mt19937_64& rng) {
  JointArray q{};
  for (std::size_t i = 0; i < kJoints; ++i) {
    q[i] = std::uniform_real_distribution<double>(config.joints[i].min, config.joints[i].max)(rng);
  }
  return q;
}

// The IK's unique answer is the pose that faces the point (r > 0) away from singular poses.
bool regular_front_pose(const Kinematics& kin, const JointArray& q) {
  const Vec3 x = kin.forward(q);
  return std::hypot(x.x(), x.y()) > Kinematics::kSingularRadiusM + 1e-6 &&
         std::abs(std::sin(q[2])) > Kinematics::kMinElbowSin + 1e-6 &&
         kin.config().upper_arm_m * std::cos(q[1]) + kin.config().forearm_m * std::cos(q[1] + q[2]) > 0.0;
}

class KinematicsTest : public ::testing::Test {
 protected:
  RobotConfig config_ = shipped_config();
  Kinematics kin_{config_};
};

TEST_F(KinematicsTest, ForwardOfZeroPoseIsStretchedAlongX) {
  const Vec3 x = kin_.forward({0.0, 0.0, 0.0});
  EXPECT_NEAR(x.x(), config_.upper_arm_m + config_.forearm_m, 1e-15);
  EXPECT_NEAR(x.y(), 0.0, 1e-15);
  EXPECT_NEAR(x.z(), config_.shoulder_height_m, 1e-15);
}

TEST_F(KinematicsTest, PositiveShoulderRaisesAndNegativeElbowLowersTheForearm) {
  EXPECT_GT(kin_.forward({0.0, 0.3, 0.0}).z(), config_.shoulder_height_m);
  EXPECT_LT(kin_.forward({0.0, 0.3, -0.6}).z(), kin_.forward({0.0, 0.3, 0.0}).z());
  EXPECT_GT(kin_.forward({0.5, 0.0, 0.0}).y(), 0.0);  // positive waist turns towards +y
}

TEST_F(KinematicsTest, InverseOfForwardRecoversJointsOverManyRandomPoses) {
  std::mt19937_64 rng(kSeed);
  int checked = 0;
  double worst_rad = 0.0;
  double worst_m = 0.0;
  while (checked < 100000) {
    const JointArray q = random_joints(config_, rng);
    if (!regular_front_pose(kin_, q)) continue;
    const Vec3 x = kin_.forward(q);
    const IkResult result = kin_.inverse(x);
    ASSERT_EQ(result.status, IkStatus::ok) << result.message;
    for (std::size_t i = 0; i < kJoints; ++i) worst_rad = std::max(worst_rad, std::abs(result.q[i] - q[i]));
    worst_m = std::max(worst_m, (kin_.forward(result.q) - x).norm());
    ++checked;
  }
  EXPECT_LT(worst_rad, 1e-9);
  EXPECT_LT(worst_m, 1e-9);
}

TEST_F(KinematicsTest, JacobianMatchesCentralFiniteDifferences) {
  std::mt19937_64 rng(kSeed + 1);
  constexpr double kStep = 1e-6;
  for (int n = 0; n < 2000; ++n) {
    const JointArray q = random_joints(config_, rng);
    const Mat3 j = kin_.jacobian(q);
    for (std::size_t c = 0; c < kJoints; ++c) {
      JointArray plus = q;
      JointArray minus = q;
      plus[c] += kStep;
      minus[c] -= kStep;
      const Vec3 column = (kin_.forward(plus) - kin_.forward(minus)) / (2.0 * kStep);
      EXPECT_LT((j.col(static_cast<Eigen::Index>(c)) - column).norm(), 1e-8) << "column " << c << " n " << n;
    }
  }
}

TEST_F(KinematicsTest, JacobianRateMatchesTheSecondDifferenceOfForwardKinematics) {
  std::mt19937_64 rng(kSeed + 2);
  std::uniform_real_distribution<double> rate(-3.0, 3.0);
  constexpr double kStep = 1e-4;
  for (int n = 0; n < 2000; ++n) {
    const JointArray q = random_joints(config_, rng);
    const Vec3 qd(rate(rng), rate(rng), rate(rng));
    auto along = [&](double e) {
      JointArray at = q;
      for (std::size_t i = 0; i < kJoints; ++i) at[i] += e * qd[static_cast<Eigen::Index>(i)];
      return kin_.forward(at);
    };
    const Vec3 second = (along(kStep) - 2.0 * along(0.0) + along(-kStep)) / (kStep * kStep);
    EXPECT_LT((kin_.jacobian_rate_times(q, qd) - second).norm(), 1e-5) << "n " << n;
  }
}

TEST_F(KinematicsTest, InverseGivesThePosesSinesAndCosinesWithoutTrigonometry) {
  std::mt19937_64 rng(kSeed + 3);
  int checked = 0;
  for (int n = 0; n < 5000; ++n) {
    const JointArray q = random_joints(config_, rng);
    if (!regular_front_pose(kin_, q)) continue;
    JointArray solved{};
    PoseTrig t;
    ASSERT_EQ(kin_.inverse_fast(kin_.forward(q), solved, t), IkStatus::ok);
    const PoseTrig want = Kinematics::trig(solved);
    EXPECT_NEAR(t.c1, want.c1, 1e-12);
    EXPECT_NEAR(t.s1, want.s1, 1e-12);
    EXPECT_NEAR(t.c2, want.c2, 1e-12);
    EXPECT_NEAR(t.s2, want.s2, 1e-12);
    EXPECT_NEAR(t.c23, want.c23, 1e-12);
    EXPECT_NEAR(t.s23, want.s23, 1e-12);
    ++checked;
  }
  EXPECT_GT(checked, 1000);
}

TEST_F(KinematicsTest, PaperWaypointsSolveWellInsideTheRanges) {
  const std::array<Vec3, 4> points = {Vec3(0.227, 0.034, 0.360), Vec3(0.318, 0.067, 0.255),
                                      Vec3(0.280, -0.100, 0.300), Vec3(0.280, 0.034, 0.360)};
  constexpr double kMarginRad = 0.05;
  for (const Vec3& p : points) {
    const IkResult result = kin_.inverse(p);
    ASSERT_EQ(result.status, IkStatus::ok) << result.message;
    EXPECT_TRUE(result.message.empty());
    EXPECT_LT((kin_.forward(result.q) - p).norm(), 1e-12);
    for (std::size_t i = 0; i < kJoints; ++i) {
      EXPECT_GT(result.q[i], config_.joints[i].min + kMarginRad) << "joint " << i;
      EXPECT_LT(result.q[i], config_.joints[i].max - kMarginRad) << "joint " << i;
    }
    EXPECT_LT(result.q[2], 0.0);  // elbow up
  }
}

TEST_F(KinematicsTest, PointBeyondReachIsUnreachableAndNamed) {
  const IkResult result = kin_.inverse(Vec3(0.6, 0.0, 0.3));
  EXPECT_EQ(result.status, IkStatus::unreachable);
  EXPECT_NE(result.message.find("point (0.600, 0.000, 0.300)"), std::string::npos) << result.message;
  EXPECT_NE(result.message.find("out of reach: 0.602 m from the shoulder, the arm reaches 0.500 m"),
            std::string::npos)
      << result.message;
}

TEST_F(KinematicsTest, PointsOutsideTheAnnulusAreUnreachable) {
  RobotConfig unequal = config_;
  unequal.forearm_m = 0.15;  // inner radius 0.10 m
  const Kinematics kin(unequal);
  const double h = unequal.shoulder_height_m;
  EXPECT_EQ(kin.inverse(Vec3(0.05, 0.0, h)).status, IkStatus::unreachable);
  EXPECT_NE(kin.inverse(Vec3(0.05, 0.0, h)).message.find("cannot fold closer than 0.100 m"),
            std::string::npos);
  EXPECT_EQ(kin.inverse(Vec3(0.41, 0.0, h)).status, IkStatus::unreachable);
  EXPECT_EQ(kin.inverse(Vec3(0.30, 0.0, h)).status, IkStatus::ok);
}

TEST_F(KinematicsTest, PointOnTheWaistAxisIsNearSingular) {
  const IkResult result = kin_.inverse(Vec3(0.005, 0.005, 0.55));
  EXPECT_EQ(result.status, IkStatus::near_singular);
  EXPECT_NE(result.message.find("point (0.005, 0.005, 0.550)"), std::string::npos) << result.message;
  EXPECT_NE(result.message.find("waist axis"), std::string::npos) << result.message;
}

TEST_F(KinematicsTest, AlmostStraightArmIsNearSingular) {
  const Vec3 p = kin_.forward({0.2, 0.3, -0.1});
  const IkResult result = kin_.inverse(p);
  EXPECT_EQ(result.status, IkStatus::near_singular);
  EXPECT_NE(result.message.find("elbow is almost straight"), std::string::npos) << result.message;
}

TEST_F(KinematicsTest, SolutionOutsideARangeNamesTheJointAndTheExcess) {
  // Behind the arm: the waist would have to turn to 3.0 rad, 0.382 rad beyond 2.618.
  const Vec3 p = kin_.forward({3.0, 0.5, -1.2});
  const IkResult result = kin_.inverse(p);
  EXPECT_EQ(result.status, IkStatus::joint_limit);
  EXPECT_NE(result.message.find("joint 'waist' at 3.000 rad, 0.382 rad outside its range [-2.618, 2.618]"),
            std::string::npos)
      << result.message;
  // Shoulder below its range: the arm pointing steeply down.
  const IkResult low = kin_.inverse(kin_.forward({0.0, -0.9, -0.8}));
  EXPECT_EQ(low.status, IkStatus::joint_limit);
  EXPECT_NE(low.message.find("joint 'shoulder' at -0.900 rad"), std::string::npos) << low.message;
}

TEST_F(KinematicsTest, InverseFastAgreesWithInverseOverRandomPoints) {
  std::mt19937_64 rng(kSeed + 2);
  std::uniform_real_distribution<double> coordinate(-0.6, 0.6);
  std::array<int, 4> by_status{};
  for (int n = 0; n < 50000; ++n) {
    const Vec3 p(coordinate(rng), coordinate(rng), coordinate(rng) + 0.25);
    JointArray q{};
    const IkStatus fast = kin_.inverse_fast(p, q);
    const IkResult full = kin_.inverse(p);
    ASSERT_EQ(fast, full.status);
    EXPECT_EQ(full.status == IkStatus::ok, full.message.empty());
    if (fast == IkStatus::ok) {
      EXPECT_EQ(q, full.q);
      EXPECT_TRUE(kin_.within_limits(q));
    }
    ++by_status[static_cast<std::size_t>(fast)];
  }
  for (int count : by_status) EXPECT_GT(count, 50);  // every status was exercised
}

TEST_F(KinematicsTest, InverseOrThrowRaisesUnprocessableWithContext) {
  try {
    kin_.inverse_or_throw(Vec3(0.6, 0.0, 0.3), "waypoint 2");
    FAIL() << "expected an exception";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::unprocessable);
    EXPECT_EQ(e.code(), "unreachable_waypoint");
    EXPECT_EQ(std::string(e.what()).rfind("waypoint 2: point (0.600, 0.000, 0.300)", 0), 0u) << e.what();
  }
  const JointArray q = kin_.inverse_or_throw(Vec3(0.227, 0.034, 0.360), "P1");
  EXPECT_LT((kin_.forward(q) - Vec3(0.227, 0.034, 0.360)).norm(), 1e-12);
}

TEST_F(KinematicsTest, WithinLimitsChecksEveryJoint) {
  EXPECT_TRUE(kin_.within_limits(config_.home));
  for (std::size_t i = 0; i < kJoints; ++i) {
    JointArray q = config_.home;
    q[i] = config_.joints[i].max + 1e-6;
    EXPECT_FALSE(kin_.within_limits(q));
    q[i] = config_.joints[i].min - 1e-6;
    EXPECT_FALSE(kin_.within_limits(q));
  }
}

}  // namespace
}  // namespace telerobot::arm
