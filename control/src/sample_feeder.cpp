#include "sample_feeder.hpp"

#include <algorithm>

namespace telerobot::control {

SampleFeeder::SampleFeeder(rt::LoopFifos& fifos, uint32_t tag, double period_s,
                           std::vector<rt::Setpoint> precomputed, std::size_t main_start)
    : fifos_(fifos),
      tag_(tag),
      period_s_(period_s),
      samples_(std::move(precomputed)),
      main_start_(main_start) {}

std::size_t SampleFeeder::push_precomputed() {
  std::size_t fresh = 0;
  while (pushed_ < samples_.size() && fifos_.input.push(samples_[pushed_])) {
    ++pushed_;
    ++fresh;
  }
  return fresh;
}

bool SampleFeeder::push(const rt::Setpoint& s) {
  if (!fifos_.input.push(s)) return false;
  ++pushed_;
  awaited_arrival_ns_ = 0;
  return true;
}

std::size_t SampleFeeder::push_live(planner::LivePlanner& planner, std::size_t consumed,
                                    std::size_t horizon) {
  const std::size_t ahead = pushed_ - std::min(consumed, pushed_);
  fresh_.clear();
  if (ahead < horizon && fifos_.input.write_available() > horizon + 1)
    planner.commit(horizon - ahead, fresh_);
  std::size_t fresh = 0;
  auto push_live = [&](const planner::LiveSample& s, const JointArray& qd) {
    rt::Setpoint sp;
    sp.q = s.q;
    sp.qd = qd;
    sp.motion_tag = tag_;
    sp.index = static_cast<uint32_t>(pushed_);
    sp.arrival_ns = awaited_arrival_ns_;
    if (push(sp)) ++fresh;
  };
  for (const auto& s : fresh_) {
    if (tail_) {
      JointArray qd{};
      for (std::size_t i = 0; i < rt::kJoints; ++i) qd[i] = (s.q[i] - tail_->q[i]) / period_s_;
      push_live(*tail_, qd);
    }
    tail_ = s;
  }
  if (tail_ && planner.at_rest()) {
    push_live(*tail_, JointArray{});
    tail_.reset();
  }
  return fresh;
}

}  // namespace telerobot::control
