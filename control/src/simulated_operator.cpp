#include "telerobot/control/simulated_operator.hpp"

#include <cmath>

namespace telerobot::control {
namespace {

core::OperatorModel::Options model_options(double velocity, planner::Policy policy, double probe_rtt_s,
                                           std::size_t max_in_flight) {
  core::OperatorModel::Options o;
  o.blend = policy == planner::Policy::blend;
  o.velocity_m_s = velocity;
  o.rtt_s = probe_rtt_s;
  o.max_in_flight = max_in_flight;
  return o;
}

}  // namespace

SimulatedOperator::SimulatedOperator(const Vec3& from, std::vector<Vec3> points, double velocity_m_s,
                                     planner::Policy policy, double rtt_s, double period_s,
                                     std::size_t max_in_flight)
    : model_(from, std::move(points),
             // The probe measures the link's round trip in whole cycles, as the link carries it.
             model_options(velocity_m_s, policy,
                           2.0 * static_cast<double>(std::llround(0.5 * rtt_s / period_s)) * period_s,
                           max_in_flight)),
      velocity_(velocity_m_s),
      policy_(policy),
      period_(period_s),
      half_rtt_cycles_(static_cast<uint64_t>(std::llround(0.5 * rtt_s / period_s))) {}

void SimulatedOperator::begin(uint64_t cycle) {
  if (sending_from_) return;
  sending_from_ = cycle + 2 * half_rtt_cycles_;
  if (half_rtt_cycles_ == 0) send(cycle);
}

void SimulatedOperator::send(uint64_t cycle) {
  if (!sending_from_ || cycle < *sending_from_) return;
  for (const std::size_t index : model_.due(seconds(cycle)))
    outbound_.push_back({cycle + half_rtt_cycles_, index + 1, false});
}

void SimulatedOperator::hear(uint64_t cycle) {
  while (!inbound_.empty() && inbound_.front().arrive <= cycle) {
    const Message m = inbound_.front();
    inbound_.pop_front();
    if (m.done) {
      model_.finished(m.seq - 1, seconds(m.arrive));
    } else {
      model_.acknowledged(m.seq - 1, seconds(m.arrive));
    }
  }
  send(cycle);
}

std::vector<Increment> SimulatedOperator::arrivals(uint64_t cycle) {
  hear(cycle);
  std::vector<Increment> out;
  while (!outbound_.empty() && outbound_.front().arrive <= cycle) {
    const uint64_t seq = outbound_.front().seq;
    outbound_.pop_front();
    Increment inc;
    inc.seq = seq;
    inc.position = model_.point(seq - 1);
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
