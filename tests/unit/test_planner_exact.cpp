// The planner's shortcuts against the straightforward computations they replace: the 3x3 LU
// against Eigen::PartialPivLU bit for bit, and the limit curve's closed form against a
// bisection of acceleration_range() to the last bit.
#include <gtest/gtest.h>

#include <cstring>
#include <random>

#include "../../planner/src/lu3.hpp"
#include "../../planner/src/scaling_grid.hpp"

using namespace telerobot;
using namespace telerobot::planner;
using namespace telerobot::planner::detail;

namespace {

bool same_bits(const Vec3& a, const Vec3& b) {
  return std::memcmp(a.data(), b.data(), sizeof(double) * 3) == 0;
}

arm::RobotConfig robot() {
  return arm::RobotConfig::load(TELEROBOT_SOURCE_DIR "/config/robot.json");
}

}  // namespace

TEST(PlannerExact, Lu3SolvesAsEigenPartialPivLuToTheBit) {
  const auto config = robot();
  const arm::Kinematics kin(config);
  std::mt19937_64 rng(31);
  std::uniform_real_distribution<double> unit(-1.0, 1.0), angle(-3.0, 3.0);
  std::uniform_int_distribution<int> pick(0, 3);
  for (int trial = 0; trial < 200000; ++trial) {
    arm::Mat3 m;
    switch (pick(rng)) {
      case 0: {  // the Jacobians the grid factors
        const JointArray q{angle(rng), angle(rng), angle(rng)};
        m = kin.jacobian(q);
        break;
      }
      case 1:  // ties between pivot candidates, zero columns below the diagonal
        for (int i = 0; i < 3; ++i) {
          for (int j = 0; j < 3; ++j) m(i, j) = static_cast<double>(pick(rng) - 1);
        }
        break;
      default:
        for (int i = 0; i < 3; ++i) {
          for (int j = 0; j < 3; ++j) m(i, j) = unit(rng) * std::pow(10.0, 3.0 * unit(rng));
        }
    }
    const Vec3 rhs(unit(rng), unit(rng), unit(rng));
    const Vec3 expected = Eigen::PartialPivLU<arm::Mat3>(m).solve(rhs);
    const Vec3 got = Lu3(m).solve(rhs);
    // NaN (a singular matrix) compares by its bits as well.
    ASSERT_TRUE(same_bits(expected, got)) << "trial " << trial << "\n"
                                          << m << "\nrhs " << rhs.transpose() << "\nEigen "
                                          << expected.transpose() << "\nLu3 " << got.transpose();
  }
}

TEST(PlannerExact, LimitCurveIsTheLargestFeasibleSpeedToABillionth) {
  std::mt19937_64 rng(47);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_int_distribution<int> pick(0, 9);
  const Vec3 amax(2.0, 1.5, 3.0);
  int below_cap = 0;
  std::vector<GridPoint> grid;
  for (int trial = 0; trial < 20000; ++trial) {
    GridPoint g;
    auto random_side = [&](Side& side) {
      for (Eigen::Index i = 0; i < 3; ++i) {
        side.a[i] = pick(rng) == 0 ? 1e-13 * unit(rng) : unit(rng) * std::pow(10.0, unit(rng));
        side.b[i] = unit(rng) * std::pow(10.0, 2.0 * unit(rng));
      }
    };
    random_side(g.right);
    g.has_left = pick(rng) < 5;
    if (g.has_left) {
      // Often nearly the same as the right side, as where a line meets an arc.
      g.left = g.right;
      if (pick(rng) < 5)
        random_side(g.left);
      else
        g.left.b += Vec3(unit(rng), unit(rng), unit(rng)) * 1e-10;
    }
    g.x_cap = std::pow(10.0, 2.0 * unit(rng));  // the assigned speed always caps it
    grid.push_back(g);
  }
  std::vector<double> mvc;
  limit_curve(grid, amax, mvc);
  ASSERT_EQ(mvc.size(), grid.size());
  for (std::size_t k = 0; k < grid.size(); ++k) {
    const GridPoint& g = grid[k];
    // The reference: bisection on acceleration_range() to the last bit.
    double lo, hi, a = 0.0, b = g.x_cap;
    if (acceleration_range(g, amax, b, lo, hi)) {
      a = b;
    } else {
      for (int it = 0; it < 200; ++it) {
        const double mid = 0.5 * (a + b);
        (acceleration_range(g, amax, mid, lo, hi) ? a : b) = mid;
      }
      ++below_cap;
    }
    EXPECT_TRUE(mvc[k] == 0.0 || acceleration_range(g, amax, mvc[k], lo, hi)) << "point " << k;
    EXPECT_LE(mvc[k], std::max(a * (1.0 + 1e-12), a + 1e-300)) << "point " << k;
    EXPECT_GE(mvc[k], a * (1.0 - 1e-9)) << "point " << k;
  }
  EXPECT_GT(below_cap, 5000);  // the limit, not the cap, decides at most points
}
