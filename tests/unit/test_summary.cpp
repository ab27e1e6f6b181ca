// The motion summary's contour error: computed as the cycles come, it must equal the
// definition (the distance of each measured point to the reference path within 400 cycles
// either side), also after the resting cycles are cut off.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "telerobot/control/summary.hpp"

namespace telerobot::control {
namespace {

double segment_distance(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}

// The definition, searched over every segment of the window.
double brute_force_contour(const std::vector<Vec3>& ref, const std::vector<Vec3>& x) {
  const std::size_t n = x.size(), w = SummaryAccumulator::kContourWindowCycles;
  double worst = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    double c = (x[k] - ref[k]).norm();
    const std::size_t lo = k > w ? k - w : 0, hi = std::min(n - 1, k + w);
    for (std::size_t j = lo; j < hi; ++j) c = std::min(c, segment_distance(x[k], ref[j], ref[j + 1]));
    worst = std::max(worst, c);
  }
  return worst;
}

planner::JointLimits limits() {
  planner::JointLimits l;
  l.max_velocity = {1.0, 1.0, 1.0};
  l.max_acceleration = {10.0, 10.0, 10.0};
  return l;
}

// A path with corners, a rest and a return over itself, followed with a lag and noise.
void make_motion(std::size_t n, std::vector<Vec3>& ref, std::vector<Vec3>& x) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 2e-6);
  Vec3 p(0.4, 0.0, 0.2);
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t leg = (k / 700) % 4;
    const Vec3 dir = leg == 0   ? Vec3(1, 0, 0)
                     : leg == 1 ? Vec3(0, 1, 0)
                     : leg == 2 ? Vec3(-1, 0, 0)
                                : Vec3(0, 0, 0);
    p += dir * 3e-5;
    ref.push_back(p);
  }
  for (std::size_t k = 0; k < n; ++k) {
    const Vec3 lagged = ref[k >= 3 ? k - 3 : 0];
    x.push_back(lagged + Vec3(noise(rng), noise(rng), noise(rng)));
  }
}

MotionSummary summarise(SummaryAccumulator& acc) {
  return acc.finish(planner::Mode::high, MotionStatus::done, 1.0, 0.1, {}, {}, {});
}

TEST(Summary, TheContourErrorIsTheDistanceToTheReferencePathWithinTheWindow) {
  std::vector<Vec3> ref, x;
  make_motion(5000, ref, x);
  SummaryAccumulator acc(0.001, limits());
  for (std::size_t k = 0; k < ref.size(); ++k) acc.add(ref[k], x[k], {}, false);
  const MotionSummary s = summarise(acc);
  EXPECT_DOUBLE_EQ(s.max_contour_error_m, brute_force_contour(ref, x));
  EXPECT_GT(s.max_contour_error_m, 1e-6);  // the noise is there
  EXPECT_LT(s.max_contour_error_m, s.max_tracking_error_m);
}

TEST(Summary, CuttingOffTheRestLeavesTheContourOfTheCyclesKept) {
  std::vector<Vec3> ref, x;
  make_motion(3000, ref, x);
  // A large error late in the motion, in the cycles that are cut off.
  for (std::size_t k = 2600; k < 2700; ++k) x[k] += Vec3(0, 0, 0.01);
  SummaryAccumulator acc(0.001, limits());
  for (std::size_t k = 0; k < ref.size(); ++k) acc.add(ref[k], x[k], {}, false);
  for (std::size_t keep : {2599u, 2450u, 1001u, 17u, 1u}) {
    acc.truncate(keep);
    const std::vector<Vec3> r(ref.begin(), ref.begin() + static_cast<std::ptrdiff_t>(keep));
    const std::vector<Vec3> m(x.begin(), x.begin() + static_cast<std::ptrdiff_t>(keep));
    const MotionSummary s = summarise(acc);
    EXPECT_EQ(s.samples, keep);
    EXPECT_DOUBLE_EQ(s.max_contour_error_m, brute_force_contour(r, m)) << "kept " << keep;
    EXPECT_LT(s.max_contour_error_m, 1e-3) << "kept " << keep;
  }
}

}  // namespace
}  // namespace telerobot::control
