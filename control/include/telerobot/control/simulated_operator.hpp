#pragma once
// The paper's remote operator in low-level mode (C2) with its network: it cuts the legs
// into increments and sends them one at a time over a link with a given round trip.
// `move_and_wait` sends the next increment when it hears that the previous one finished;
// `blend` as soon as the previous one is acknowledged. Time is counted in control cycles,
// so lockstep runs are deterministic.
#include <cstdint>
#include <deque>
#include <vector>

#include "telerobot/control/types.hpp"

namespace telerobot::control {

class SimulatedOperator {
 public:
  SimulatedOperator(std::vector<Vec3> points, double velocity_m_s, planner::Policy policy, double rtt_s,
                    double period_s);

  // The operator starts sending at `cycle`.
  void begin(uint64_t cycle);
  // Increments that reach the local controller at `cycle`.
  std::vector<Increment> arrivals(uint64_t cycle);
  // The local controller acknowledged / finished an increment at `cycle`.
  void acknowledged(uint64_t seq, uint64_t cycle);
  void finished(uint64_t seq, uint64_t cycle);

  bool all_sent() const noexcept { return next_ >= points_.size() && outbound_.empty(); }
  std::size_t total() const noexcept { return points_.size(); }

 private:
  struct Message {
    uint64_t arrive;
    uint64_t seq;
    bool done;  // operator-bound: finished (true) or acknowledged (false)
  };
  void send(uint64_t cycle);
  void hear(uint64_t cycle);

  std::vector<Vec3> points_;
  double velocity_;
  planner::Policy policy_;
  uint64_t half_rtt_cycles_;
  bool begun_ = false;
  std::size_t next_ = 0;          // index of the next increment to send
  std::deque<Message> outbound_;  // operator -> controller (seq only; the point is points_[seq-1])
  std::deque<Message> inbound_;   // controller -> operator
};

}  // namespace telerobot::control
