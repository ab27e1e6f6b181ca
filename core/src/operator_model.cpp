#include "telerobot/core/operator_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace telerobot::core {

void RttEstimator::sample(double rtt_s) noexcept {
  if (!std::isfinite(rtt_s) || rtt_s < 0.0) return;
  if (!known_) {
    known_ = true;
    srtt_ = rtt_s;
    rttvar_ = rtt_s / 2.0;
    return;
  }
  rttvar_ = 0.75 * rttvar_ + 0.25 * std::abs(srtt_ - rtt_s);
  srtt_ = 0.875 * srtt_ + 0.125 * rtt_s;
}

OperatorModel::OperatorModel(const Vec3& from, std::vector<Vec3> points, Options options)
    : points_(std::move(points)), options_(options), sent_at_(points_.size(), 0.0), acked_(points_.size()) {
  // The shortest increment sets the pace the window must keep up with.
  double shortest = std::numeric_limits<double>::infinity();
  Vec3 previous = from;
  for (const Vec3& p : points_) {
    const double length = (p - previous).norm();
    if (length > 1e-9) shortest = std::min(shortest, length);
    previous = p;
  }
  const double v = options_.velocity_m_s > 0.0 ? options_.velocity_m_s : 1.0;
  increment_time_s_ = std::isfinite(shortest) ? shortest / v : 0.0;
  if (options_.rtt_s > 0.0) rtt_.sample(options_.rtt_s);
  options_.max_in_flight = std::max<std::size_t>(1, options_.max_in_flight);
}

std::size_t OperatorModel::window() const noexcept {
  if (!options_.blend) return 1;
  std::size_t w = 1 + options_.extra;
  if (rtt_.known() && increment_time_s_ > 0.0) {
    const double cover = rtt_.bound_s() * (1.0 + options_.margin) / increment_time_s_;
    w += static_cast<std::size_t>(std::ceil(std::min(cover, 1e6)));
  }
  return std::min(w, options_.max_in_flight);
}

std::vector<std::size_t> OperatorModel::due(double now_s) {
  std::vector<std::size_t> out;
  const std::size_t w = window();
  while (next_ < points_.size() && next_ - done_ < w) {
    sent_at_[next_] = now_s;
    out.push_back(next_++);
  }
  return out;
}

void OperatorModel::acknowledged(std::size_t index, double now_s) {
  if (index >= next_ || acked_[index]) return;
  acked_[index] = true;
  rtt_.sample(now_s - sent_at_[index]);
}

void OperatorModel::finished(std::size_t index, double /*now_s*/) {
  if (index >= next_) return;  // never counts what was not sent
  done_ = std::max(done_, index + 1);
}

}  // namespace telerobot::core
