// The planner's shortcuts against the straightforward computations they replace: the 3x3 LU
// against Eigen::PartialPivLU bit for bit, the limit curve's closed form against a bisection
// of acceleration_range() to the last bit, and an interval's end speeds against a scan and a
// bisection of the feasibility of its constant acceleration.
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

namespace {

// The reference for an interval's speeds: constant u between the two ends, within both
// ends' acceleration_range().
bool interval_feasible(const GridPoint& g0, const GridPoint& g1, double ds, const Vec3& amax, double x0,
                       double x1) {
  double lo0, hi0, lo1, hi1;
  if (!acceleration_range(g0, amax, x0, lo0, hi0) || !acceleration_range(g1, amax, x1, lo1, hi1))
    return false;
  const double u = (x1 - x0) / (2.0 * ds);
  return std::max(lo0, lo1) <= u && u <= std::min(hi0, hi1);
}

// The top of the feasible x at one end, the other end's x given, by a scan of [0, cap] for a
// feasible point and a bisection above the highest one found; false when the scan finds none.
template <typename Feasible>
bool reference_top(double cap, Feasible feasible, double& top) {
  constexpr int kScan = 4000;
  int found = -1;
  for (int i = kScan; i >= 0 && found < 0; --i) {
    if (feasible(cap * i / kScan)) found = i;
  }
  if (found < 0) return false;
  if (found == kScan) {
    top = cap;
    return true;
  }
  double a = cap * found / kScan, b = cap * (found + 1) / kScan;
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (a + b);
    (feasible(mid) ? a : b) = mid;
  }
  top = a;
  return true;
}

GridPoint random_point(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_int_distribution<int> pick(0, 9);
  GridPoint g;
  auto random_side = [&](Side& side) {
    for (Eigen::Index i = 0; i < 3; ++i) {
      side.a[i] = unit(rng) * std::pow(10.0, 0.5 * unit(rng));
      side.b[i] = unit(rng) * std::pow(10.0, 1.5 * unit(rng));
    }
  };
  random_side(g.right);
  g.has_left = pick(rng) < 3;
  if (g.has_left) random_side(g.left);
  g.x_cap = std::pow(10.0, 2.0 * unit(rng));
  return g;
}

}  // namespace

// The time scaler's passes take each interval's far (or near) end speed as the largest one a
// constant path acceleration reaches within both ends' joint limits. Iterating one end's
// range at the other's last value, as before, could settle on 0 where the largest was well
// above it (a point at rest mid-path, which gave a joint jump on a coarser grid).
TEST(PlannerExact, AnIntervalsEndSpeedIsTheLargestFeasibleToABillionth) {
  std::mt19937_64 rng(53);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const Vec3 amax(2.0, 1.5, 3.0);
  int forward_feasible = 0, backward_feasible = 0, forward_below_cap = 0, backward_below_cap = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    const GridPoint g0 = random_point(rng), g1 = random_point(rng);
    const double ds = std::pow(10.0, -5.0 + 2.0 * unit(rng));
    std::vector<double> mvc;
    limit_curve({g0, g1}, amax, mvc);
    for (int direction = 0; direction < 2; ++direction) {
      const bool fwd = direction == 0;
      // The given end somewhere under its limit curve, the other's cap somewhere near its own.
      const double given = (fwd ? mvc[0] : mvc[1]) * unit(rng);
      const double cap = std::max(1e-9, (fwd ? mvc[1] : mvc[0]) * (0.5 + unit(rng)));
      auto feasible = [&](double x) {
        return fwd ? interval_feasible(g0, g1, ds, amax, given, x)
                   : interval_feasible(g0, g1, ds, amax, x, given);
      };
      double got = -1.0, top = -1.0;
      const bool ok = fwd ? largest_next_speed(g0, g1, ds, amax, given, cap, got)
                          : largest_previous_speed(g0, g1, ds, amax, given, cap, got);
      const bool found = reference_top(cap, feasible, top);
      if (found) {
        ASSERT_TRUE(ok) << "trial " << trial << (fwd ? " forward" : " backward");
        EXPECT_NEAR(got, top, 1e-9 * std::max(top, 1e-9))
            << "trial " << trial << (fwd ? " forward" : " backward");
        (fwd ? forward_feasible : backward_feasible) += 1;
        if (top < cap) (fwd ? forward_below_cap : backward_below_cap) += 1;
      }
      if (ok) {  // feasible to rounding: the limits at both ends hold for the interval's u
        const double x0 = fwd ? given : got, x1 = fwd ? got : given, u = (x1 - x0) / (2.0 * ds);
        for (const GridPoint* g : {&g0, &g1}) {
          const double x = g == &g0 ? x0 : x1;
          for (const Side* side : {&g->right, g->has_left ? &g->left : &g->right}) {
            for (Eigen::Index i = 0; i < 3; ++i)
              EXPECT_LE(std::abs(side->a[i] * u + side->b[i] * x), amax[i] * (1.0 + 1e-9))
                  << "trial " << trial;
          }
        }
      }
    }
  }
  // About half the random pairs have a feasible x (2086 and 1991 when written), and there the
  // joints, not the cap, decide almost always.
  EXPECT_GT(forward_feasible, 1500);
  EXPECT_GT(backward_feasible, 1500);
  EXPECT_GT(forward_below_cap, 1500);
  EXPECT_GT(backward_below_cap, 1500);
}
