#pragma once
// The remote operator's sending rule in low-level supervisory control: one model for every
// operator we ship (telerobot-sim's simulated operator, the server's built-in operator of a
// low-level POST /api/v1/motions, and telerobotctl increments). Pure logic, no clock and no
// I/O: the caller says what time it is and what it heard, the model says what to send.
//
//  move_and_wait  the paper's C2: the next increment once the arm has done the previous one.
//  blend          a bandwidth-delay window: enough increments in flight (sent and not yet
//                 done by the arm) to cover the measured round trip plus a margin, so the
//                 controller's queue never runs dry while news of the arm is on its way back.
//                 The window only ever holds increments of the path the operator has decided
//                 (the points given), never more than the server's queue takes.
#include <cstddef>
#include <vector>

#include "telerobot/core/geometry.hpp"

namespace telerobot::core {

class RttEstimator {
 public:
  // RFC 6298's smoothed round trip and its variation.
  void sample(double rtt_s) noexcept;
  bool known() const noexcept { return known_; }
  double smoothed_s() const noexcept { return srtt_; }
  // What the window must cover: the smoothed round trip plus four times its variation.
  double bound_s() const noexcept { return srtt_ + 4.0 * rttvar_; }

 private:
  bool known_ = false;
  double srtt_ = 0.0, rttvar_ = 0.0;
};

class OperatorModel {
 public:
  struct Options {
    bool blend = false;
    double velocity_m_s = 0.02;
    double rtt_s = 0.0;               // round trip measured before the first increment (a probe)
    double margin = 0.5;              // the window covers (1 + margin) x the round-trip bound
    std::size_t extra = 2;            // and this many increments more
    std::size_t max_in_flight = 256;  // the server's live queue (controller max_queued_increments)
  };

  // `from`: where the arm is when the first increment starts; `points`: the increments' ends.
  OperatorModel(const Vec3& from, std::vector<Vec3> points, Options options);

  // Indices (0-based, ascending) of the increments to send at `now_s`; they count as sent.
  std::vector<std::size_t> due(double now_s);
  // The controller acknowledged increment `index` (heard at `now_s`): a round-trip sample.
  void acknowledged(std::size_t index, double now_s);
  // The arm finished increment `index` (and so every one before it).
  void finished(std::size_t index, double now_s);

  std::size_t total() const noexcept { return points_.size(); }
  std::size_t sent() const noexcept { return next_; }
  std::size_t done() const noexcept { return done_; }
  bool all_sent() const noexcept { return next_ >= points_.size(); }
  bool all_done() const noexcept { return done_ >= points_.size(); }
  const Vec3& point(std::size_t index) const { return points_.at(index); }
  // Increments allowed in flight now (1 under move_and_wait).
  std::size_t window() const noexcept;
  // The shortest time one increment takes at the assigned velocity.
  double increment_time_s() const noexcept { return increment_time_s_; }
  const RttEstimator& rtt() const noexcept { return rtt_; }

 private:
  std::vector<Vec3> points_;
  Options options_;
  double increment_time_s_ = 0.0;
  std::vector<double> sent_at_;
  std::vector<bool> acked_;
  std::size_t next_ = 0;  // next to send
  std::size_t done_ = 0;  // increments done by the arm
  RttEstimator rtt_;
};

}  // namespace telerobot::core
