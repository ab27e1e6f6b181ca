#include "telerobot/control/simulated_operator.hpp"

#include <cmath>

namespace telerobot::control {

SimulatedOperator::SimulatedOperator(std::vector<Vec3> points, double velocity_m_s, planner::Policy policy,
                                     double rtt_s, double period_s)
    : points_(std::move(points)),
      velocity_(velocity_m_s),
      policy_(policy),
      half_rtt_cycles_(static_cast<uint64_t>(std::llround(0.5 * rtt_s / period_s))) {}

void SimulatedOperator::begin(uint64_t cycle) {
  if (begun_) return;
  begun_ = true;
  send(cycle);
}

void SimulatedOperator::send(uint64_t cycle) {
  if (next_ >= points_.size()) return;
  ++next_;
  outbound_.push_back({cycle + half_rtt_cycles_, next_, false});
}

void SimulatedOperator::hear(uint64_t cycle) {
  while (!inbound_.empty() && inbound_.front().arrive <= cycle) {
    const Message m = inbound_.front();
    inbound_.pop_front();
    const bool wanted = policy_ == planner::Policy::blend ? !m.done : m.done;
    if (wanted && m.seq == next_) send(m.arrive);
  }
}

std::vector<Increment> SimulatedOperator::arrivals(uint64_t cycle) {
  hear(cycle);
  std::vector<Increment> out;
  while (!outbound_.empty() && outbound_.front().arrive <= cycle) {
    const uint64_t seq = outbound_.front().seq;
    outbound_.pop_front();
    Increment inc;
    inc.seq = seq;
    inc.position = points_[seq - 1];
    inc.velocity_m_s = velocity_;
    inc.policy = policy_;
    out.push_back(inc);
  }
  return out;
}

void SimulatedOperator::acknowledged(uint64_t seq, uint64_t cycle) {
  inbound_.push_back({cycle + half_rtt_cycles_, seq, false});
  if (half_rtt_cycles_ == 0) hear(cycle);
}

void SimulatedOperator::finished(uint64_t seq, uint64_t cycle) {
  inbound_.push_back({cycle + half_rtt_cycles_, seq, true});
  if (half_rtt_cycles_ == 0) hear(cycle);
}

}  // namespace telerobot::control
