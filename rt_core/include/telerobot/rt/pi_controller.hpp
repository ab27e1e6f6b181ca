#pragma once
// Per-joint PI control of the joint error with velocity feed-forward, conditional-integration
// anti-windup and output saturation. All members are real-time safe.
#include <algorithm>

#include "telerobot/rt/types.hpp"

namespace telerobot::rt {

class PiController {
 public:
  struct Gains {
    JointArray kp{};
    JointArray ki{};
    double integral_limit = 0.3;  // rad/s
    JointArray output_limit{};    // rad/s
  };

  explicit PiController(const Gains& gains) noexcept : gains_(gains) {}

  // Velocity command (rad/s) for one period. Sets `saturated` when any joint hit its limit.
  // @note real-time safe.
  JointArray update(const JointArray& q_ref, const JointArray& qd_ref, const JointArray& q, double period_s,
                    bool& saturated) noexcept {
    JointArray u{};
    saturated = false;
    for (std::size_t i = 0; i < kJoints; ++i) {
      const double error = q_ref[i] - q[i];
      const double candidate = integral_[i] + gains_.ki[i] * error * period_s;
      const double integral = std::clamp(candidate, -gains_.integral_limit, gains_.integral_limit);
      const double raw = qd_ref[i] + gains_.kp[i] * error + integral;
      const double limit = gains_.output_limit[i];
      u[i] = std::clamp(raw, -limit, limit);
      // Anti-windup: integrate only while the output is not pushed further into saturation.
      const bool pushing_out = (raw > limit && error > 0.0) || (raw < -limit && error < 0.0);
      if (!pushing_out) integral_[i] = integral;
      if (raw != u[i]) saturated = true;
    }
    return u;
  }

  // @note real-time safe.
  void reset() noexcept { integral_ = JointArray{}; }
  const JointArray& integral() const noexcept { return integral_; }

 private:
  Gains gains_;
  JointArray integral_{};
};

}  // namespace telerobot::rt
