// The speed profile's queries: arc length and speed at a time, time at an arc length.
#include <algorithm>
#include <cmath>

#include "telerobot/planner/time_scaling.hpp"

namespace telerobot::planner {

void TimedPath::state_at(double t, double& s, double& s_dot, std::size_t& hint) const noexcept {
  if (t <= 0.0 || t_.size() < 2) {
    s = 0.0;
    s_dot = x_.empty() ? 0.0 : std::sqrt(x_.front());
    return;
  }
  if (t >= t_.back()) {
    s = s_.back();
    s_dot = 0.0;
    return;
  }
  std::size_t k = std::min(hint, t_.size() - 2);
  while (k > 0 && t_[k] > t) --k;
  while (k + 2 < t_.size() && t_[k + 1] <= t) ++k;
  hint = k;
  const double v0 = v_[k];
  const double u = u_[k];
  const double tau = t - t_[k];
  s = std::min(s_[k] + v0 * tau + 0.5 * u * tau * tau, s_[k + 1]);
  s_dot = std::max(0.0, v0 + u * tau);
}

void TimedPath::joints_at(double s, std::size_t& hint, JointArray& q) const noexcept {
  const std::size_t n = s_.size();
  if (n < 2) return;
  std::size_t k = std::min(hint, n - 2);
  while (k > 0 && s_[k] > s) --k;
  while (k + 2 < n && s_[k + 1] < s) ++k;
  hint = k;
  const double tau = std::clamp((s - s_[k]) * per_length_[k], 0.0, 1.0);
  const Vec3* c = joints_[k].c;
  for (Eigen::Index i = 0; i < 3; ++i)
    q[static_cast<std::size_t>(i)] = c[0][i] + tau * (c[1][i] + tau * (c[2][i] + tau * c[3][i]));
}

double TimedPath::time_at(double s) const noexcept {
  const auto it = std::lower_bound(s_.begin(), s_.end(), s);
  if (it == s_.end()) return duration_s();
  return t_[static_cast<std::size_t>(it - s_.begin())];
}

double TimedPath::peak_speed() const noexcept {
  double peak = 0.0;
  for (double x : x_) peak = std::max(peak, std::sqrt(x));
  return peak;
}

}  // namespace telerobot::planner
