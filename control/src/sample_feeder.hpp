#pragma once
// Private: the feeder of one motion. It streams the motion's samples into FIFO_INPUT: first
// the precomputed ones (the approach, and the whole motion in high mode), then, in low mode,
// the live planner's, committed a short horizon ahead of the loop. It never commits a sample
// the FIFO cannot take now (a committed sample must never be lost).
#include <cstdint>
#include <optional>
#include <vector>

#include "telerobot/planner/live_planner.hpp"
#include "telerobot/rt/fifo.hpp"

namespace telerobot::control {

using rt::JointArray;

class SampleFeeder {
 public:
  SampleFeeder(rt::LoopFifos& fifos, uint32_t tag, double period_s, std::vector<rt::Setpoint> precomputed,
               std::size_t main_start);

  uint32_t tag() const noexcept { return tag_; }
  // Index of the first sample of the motion proper (after the approach).
  std::size_t main_start() const noexcept { return main_start_; }
  std::size_t precomputed() const noexcept { return samples_.size(); }
  std::size_t pushed() const noexcept { return pushed_; }
  bool precomputed_pushed() const noexcept { return pushed_ >= samples_.size(); }
  // Where the precomputed samples leave the arm (`otherwise` when there are none).
  JointArray end_of_precomputed(const JointArray& otherwise) const noexcept {
    return samples_.empty() ? otherwise : samples_.back().q;
  }
  // A live sample is held back until its successor gives its velocity.
  bool holding_tail() const noexcept { return tail_.has_value(); }

  // Pushes the precomputed samples the FIFO takes; returns how many.
  std::size_t push_precomputed();
  // Commits up to `horizon` samples of `planner` ahead of the loop (which has executed
  // `consumed`) and pushes them; returns how many were pushed.
  std::size_t push_live(planner::LivePlanner& planner, std::size_t consumed, std::size_t horizon);
  // The next sample pushed carries `arrival_ns`: the arm waits for the increment that came then.
  void await(int64_t arrival_ns) noexcept { awaited_arrival_ns_ = arrival_ns; }

 private:
  bool push(const rt::Setpoint& s);

  rt::LoopFifos& fifos_;
  uint32_t tag_;
  double period_s_;
  std::vector<rt::Setpoint> samples_;
  std::size_t main_start_;
  std::size_t pushed_ = 0;
  std::optional<planner::LiveSample> tail_;
  int64_t awaited_arrival_ns_ = 0;
  std::vector<planner::LiveSample> fresh_;  // scratch, reused
};

}  // namespace telerobot::control
