// After sampling: the joint velocities and the sampled limit check.
#include <cmath>

#include "telerobot/planner/time_scaling.hpp"

namespace telerobot::planner {

void finish(Trajectory& trajectory) {
  const std::size_t n = trajectory.q.size();
  // Written once (assign() would zero every element before it is computed). Times the
  // rate rather than divided by the period: a division per joint and sample was most of it.
  const double rate = 1.0 / trajectory.period_s;
  trajectory.qd.clear();
  trajectory.qd.reserve(n);
  // Each element built in place from its three values: filling a local array joint by joint
  // and copying it made every copy wait on its three stores (most of this loop's time).
  for (std::size_t k = 0; k + 1 < n; ++k) {
    const JointArray& a = trajectory.q[k];
    const JointArray& b = trajectory.q[k + 1];
    trajectory.qd.push_back({(b[0] - a[0]) * rate, (b[1] - a[1]) * rate, (b[2] - a[2]) * rate});
  }
  if (n > 0) trajectory.qd.push_back(JointArray{});
}

LimitReport check_limits(const Trajectory& trajectory, const JointLimits& limits) {
  LimitReport report;
  const double T = trajectory.period_s;
  const auto& q = trajectory.q;
  // Ratios by multiplication with reciprocals worked out once (four divisions per joint and
  // sample were a tenth of planning the paper's path).
  JointArray per_velocity{}, per_acceleration{};
  for (std::size_t i = 0; i < 3; ++i) {
    per_velocity[i] = 1.0 / (T * limits.max_velocity[i]);
    per_acceleration[i] = 1.0 / (T * T * limits.max_acceleration[i]);
  }
  // The joints' extremes on the way, in the same pass (the loads are shared; a pass of its own
  // was a twentieth of planning the paper's path), in locals (in the report's arrays they went
  // through memory). Min and max skip a NaN; the sums keep it (an infinity, which could make
  // them NaN too, is outside every range anyway).
  double lo0 = 0.0, lo1 = 0.0, lo2 = 0.0, hi0 = 0.0, hi1 = 0.0, hi2 = 0.0, sum0 = 0.0, sum1 = 0.0, sum2 = 0.0;
  if (!q.empty()) {
    lo0 = hi0 = sum0 = q.front()[0];
    lo1 = hi1 = sum1 = q.front()[1];
    lo2 = hi2 = sum2 = q.front()[2];
  }
  auto extremes = [](double value, double& lo, double& hi, double& sum) {
    lo = value < lo ? value : lo;
    hi = value > hi ? value : hi;
    sum += value;
  };
  for (std::size_t k = 0; k + 1 < q.size(); ++k) {
    extremes(q[k + 1][0], lo0, hi0, sum0);
    extremes(q[k + 1][1], lo1, hi1, sum1);
    extremes(q[k + 1][2], lo2, hi2, sum2);
    for (std::size_t i = 0; i < 3; ++i) {
      const double v = std::abs(q[k + 1][i] - q[k][i]) * per_velocity[i];
      if (v > report.peak_velocity_ratio) {
        report.peak_velocity_ratio = v;
        report.velocity_joint = static_cast<int>(i);
        report.velocity_sample = k;
      }
      if (k == 0) continue;
      const double a = std::abs(q[k + 1][i] - 2.0 * q[k][i] + q[k - 1][i]) * per_acceleration[i];
      if (a > report.peak_acceleration_ratio) {
        report.peak_acceleration_ratio = a;
        report.acceleration_joint = static_cast<int>(i);
        report.acceleration_sample = k;
      }
    }
  }
  report.q_min = {lo0, lo1, lo2};
  report.q_max = {hi0, hi1, hi2};
  report.has_nan = std::isnan(sum0 + sum1 + sum2);
  return report;
}

std::optional<RangeExcess> first_outside_range(const Trajectory& trajectory, const arm::RobotConfig& robot,
                                               double tolerance_rad) {
  JointArray lo{}, hi{};
  for (std::size_t i = 0; i < 3; ++i) {
    lo[i] = robot.joints[i].min - tolerance_rad;
    hi[i] = robot.joints[i].max + tolerance_rad;
  }
  for (std::size_t k = 0; k < trajectory.q.size(); ++k) {
    const JointArray& q = trajectory.q[k];
    for (std::size_t i = 0; i < 3; ++i) {
      if (!(q[i] >= lo[i] && q[i] <= hi[i])) {  // NaN is outside too
        const double excess = q[i] < lo[i] ? robot.joints[i].min - q[i] : q[i] - robot.joints[i].max;
        return RangeExcess{k, i, excess};
      }
    }
  }
  return std::nullopt;
}

}  // namespace telerobot::planner
