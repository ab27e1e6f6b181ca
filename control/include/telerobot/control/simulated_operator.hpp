#pragma once
// The paper's remote operator in low-level mode (C2) with its network: it cuts the legs
// into increments and sends them over a link with a given round trip, deciding what to send
// with the same core::OperatorModel as telerobotctl (move_and_wait: the next increment once
// the previous is done; blend: a window that covers the round trip). Before the first
// increment it measures the round trip with one probe, as a real operator would. Time is
// counted in control cycles, so lockstep runs are deterministic.
#include <cstdint>
#include <deque>
#include <optional>
#include <vector>

#include "telerobot/control/types.hpp"
#include "telerobot/core/operator_model.hpp"

namespace telerobot::control {

class SimulatedOperator {
 public:
  SimulatedOperator(const Vec3& from, std::vector<Vec3> points, double velocity_m_s, planner::Policy policy,
                    double rtt_s, double period_s, std::size_t max_in_flight);

  // The operator starts (probes the link, then sends) at `cycle`.
  void begin(uint64_t cycle);
  // Increments that reach the local controller at `cycle`.
  std::vector<Increment> arrivals(uint64_t cycle);
  // The local controller acknowledged / finished an increment at `cycle`.
  void acknowledged(uint64_t seq, uint64_t cycle);
  void finished(uint64_t seq, uint64_t cycle);

  bool all_sent() const noexcept { return model_.all_sent() && outbound_.empty(); }
  std::size_t total() const noexcept { return model_.total(); }
  const core::OperatorModel& model() const noexcept { return model_; }

 private:
  struct Message {
    uint64_t arrive;
    uint64_t seq;
    bool done;  // operator-bound: finished (true) or acknowledged (false)
  };
  double seconds(uint64_t cycle) const noexcept { return static_cast<double>(cycle) * period_; }
  void hear(uint64_t cycle);
  void send(uint64_t cycle);

  core::OperatorModel model_;
  double velocity_;
  planner::Policy policy_;
  double period_;
  uint64_t half_rtt_cycles_;
  std::optional<uint64_t> sending_from_;  // the probe's answer is back at this cycle
  std::deque<Message> outbound_;          // operator -> controller (seq = index + 1)
  std::deque<Message> inbound_;           // controller -> operator
};

}  // namespace telerobot::control
