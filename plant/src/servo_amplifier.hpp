#pragma once
// One joint's servo amplifier: a PI velocity loop with a torque limit, as in the analogue
// amplifiers behind the paper's D/A converters. Private to the simulated arm, which keeps
// the integral state.
#include <algorithm>

namespace telerobot::plant {

struct AmplifierGains {
  double kv_n_m_s = 0.0;
  double ki_n_m_per_rad = 0.0;
  double torque_limit_n_m = 0.0;
};

// Torque for one substep of `dt_s` at velocity error `error_rad_s` (command - measured).
// The integral stops while the output is saturated in the error's direction (conditional
// integration), so a long saturated step does not wind it up. @note real-time safe.
inline double amplifier_torque(const AmplifierGains& g, double& integral_rad, double error_rad_s,
                               double dt_s) noexcept {
  const double limit = g.torque_limit_n_m;
  const double candidate = integral_rad + error_rad_s * dt_s;
  const double unclamped = g.kv_n_m_s * error_rad_s + g.ki_n_m_per_rad * candidate;
  const bool pushing_into_limit =
      (unclamped > limit && error_rad_s > 0.0) || (unclamped < -limit && error_rad_s < 0.0);
  if (!pushing_into_limit) integral_rad = candidate;
  if (g.ki_n_m_per_rad > 0.0) {
    integral_rad = std::clamp(integral_rad, -limit / g.ki_n_m_per_rad, limit / g.ki_n_m_per_rad);
  }
  return std::clamp(g.kv_n_m_s * error_rad_s + g.ki_n_m_per_rad * integral_rad, -limit, limit);
}

// The integral at which the amplifier outputs `torque_n_m` at zero error: an arm put at rest
// then holds its pose, as it would once the real amplifier had settled.
inline double amplifier_preload(const AmplifierGains& g, double torque_n_m) noexcept {
  const double torque = std::clamp(torque_n_m, -g.torque_limit_n_m, g.torque_limit_n_m);
  return g.ki_n_m_per_rad > 0.0 ? torque / g.ki_n_m_per_rad : 0.0;
}

}  // namespace telerobot::plant
