// The planner's shortcuts against the straightforward computations they replace, bit for
// bit: the 3x3 LU against Eigen::PartialPivLU, and the limit curve's bracketed feasibility
// test against acceleration_range().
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

TEST(PlannerExact, BracketedRangeDecidesAsAccelerationRangeInsideItsBracket) {
  std::mt19937_64 rng(47);
  std::uniform_real_distribution<double> unit(-1.0, 1.0), pos(0.0, 1.0);
  std::uniform_int_distribution<int> pick(0, 9);
  const Vec3 amax(2.0, 1.5, 3.0);
  int decided_both_ways = 0;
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
    // The brackets limit_curve() uses: around where feasibility ends.
    double lo, hi, a = 0.0, b = 1e4;
    for (int it = 0; it < 200; ++it) {
      const double mid = 0.5 * (a + b);
      (acceleration_range(g, amax, mid, lo, hi) ? a : b) = mid;
    }
    const double width = pick(rng) < 5 ? 1e-9 : 1e-6;
    const double x_lo = a * (1.0 - width), x_hi = a * (1.0 + width);
    if (!(x_lo > 0.0)) continue;
    const BracketedRange inside(g, amax, x_lo, x_hi);
    bool seen[2] = {false, false};
    for (int k = 1; k < 400; ++k) {
      const double x = x_lo + (x_hi - x_lo) * (k < 200 ? k / 400.0 : pos(rng));
      if (!(x > x_lo && x < x_hi)) continue;
      const bool expected = acceleration_range(g, amax, x, lo, hi);
      ASSERT_EQ(inside.feasible(x), expected) << "trial " << trial << " x " << x;
      seen[expected] = true;
    }
    // And at the neighbouring doubles of the boundary, where rounding decides.
    double x = std::nextafter(a, 0.0);
    for (int n = 0; n < 4; ++n, x = std::nextafter(x, 1e300)) {
      if (!(x > x_lo && x < x_hi)) continue;
      ASSERT_EQ(inside.feasible(x), acceleration_range(g, amax, x, lo, hi))
          << "trial " << trial << " x " << x;
    }
    if (seen[0] && seen[1]) ++decided_both_ways;
  }
  EXPECT_GT(decided_both_ways, 5000);  // the brackets do hold the boundary
}
