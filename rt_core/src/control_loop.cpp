#include "telerobot/rt/control_loop.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace telerobot::rt {
namespace {

PiController::Gains make_gains(const LoopConfig& config) {
  PiController::Gains gains;
  gains.kp = config.kp_per_s;
  gains.ki = config.ki_per_s2;
  gains.integral_limit = config.integral_limit_rad_s;
  for (std::size_t i = 0; i < kJoints; ++i) {
    gains.output_limit[i] =
        std::min(config.max_velocity[i] * config.command_velocity_margin, config.dac_full_scale_rad_s);
  }
  return gains;
}

}  // namespace

ControlLoop::ControlLoop(const LoopConfig& config, ServoInterface& servo, LoopFifos& fifos)
    : config_(config), servo_(servo), fifos_(fifos), pi_(make_gains(config)) {
  count_to_rad_ = 2.0 * std::numbers::pi / static_cast<double>(config.encoder_counts_per_rev);
  dac_max_code_ = (1 << (config.dac_bits - 1)) - 1;
  dac_scale_ = static_cast<double>(dac_max_code_) / config.dac_full_scale_rad_s;
}

void ControlLoop::initialise() noexcept {
  estop_seen_ = fifos_.estop_requests.load(std::memory_order_acquire);
  read_position();
  q_ref_ = q_;
  qd_ref_ = JointArray{};
  pi_.reset();
  mode_ = LoopMode::hold;
}

void ControlLoop::read_position() noexcept {
  CountArray counts{};
  servo_.read_counts(counts);
  for (std::size_t i = 0; i < kJoints; ++i) q_[i] = static_cast<double>(counts[i]) * count_to_rad_;
}

void ControlLoop::handle_command(const Command& command) noexcept {
  switch (command.type) {
    case CommandType::start:
      if (mode_ == LoopMode::estop || mode_ == LoopMode::fault || command.motion_tag <= cancelled_tag_)
        return;
      if (mode_ == LoopMode::track && command.motion_tag == active_tag_) {
        remaining_ += command.sample_count;  // the same motion streams in: extend it
        return;
      }
      if (mode_ == LoopMode::stopping) return;  // a stop finishes before anything new starts
      active_tag_ = command.motion_tag;
      remaining_ = command.sample_count;
      late_periods_ = 0;
      behind_ = 0;
      mode_ = LoopMode::track;
      return;
    case CommandType::stop:
      if (mode_ == LoopMode::track) begin_stop();
      cancelled_tag_ = active_tag_;
      return;
    case CommandType::hold:
      if (mode_ == LoopMode::track) {
        cancelled_tag_ = active_tag_;
        remaining_ = 0;
        qd_ref_ = JointArray{};
        mode_ = LoopMode::hold;
      }
      return;
    case CommandType::estop:
      if (mode_ != LoopMode::fault) mode_ = LoopMode::estop;
      cancelled_tag_ = active_tag_;
      remaining_ = 0;
      return;
    case CommandType::reset:
      fault_after_stop_ = false;
      if (mode_ == LoopMode::estop || mode_ == LoopMode::fault) {
        q_ref_ = q_;  // hold where the arm came to rest, never jump back
        qd_ref_ = JointArray{};
        pi_.reset();
        mode_ = LoopMode::hold;
      }
      return;
  }
}

void ControlLoop::begin_stop() noexcept {
  // Decelerate every joint at a rate that brings all of them to rest at the same instant,
  // no joint above its acceleration limit: the reference keeps its direction in joint space.
  double stop_time = 0.0;
  for (std::size_t i = 0; i < kJoints; ++i) {
    stop_time = std::max(stop_time, std::abs(qd_ref_[i]) / config_.max_acceleration[i]);
  }
  for (std::size_t i = 0; i < kJoints; ++i) {
    stop_deceleration_[i] = stop_time > 0.0 ? qd_ref_[i] / stop_time : 0.0;
  }
  remaining_ = 0;
  mode_ = LoopMode::stopping;
}

void ControlLoop::advance_stop_ramp() noexcept {
  bool moving = false;
  for (std::size_t i = 0; i < kJoints; ++i) {
    const double v = qd_ref_[i];
    double next = v - stop_deceleration_[i] * config_.period_s;
    if ((v > 0.0 && next <= 0.0) || (v < 0.0 && next >= 0.0)) next = 0.0;
    q_ref_[i] += 0.5 * (v + next) * config_.period_s;
    qd_ref_[i] = next;
    moving = moving || next != 0.0;
  }
  if (!moving) {
    mode_ = fault_after_stop_ ? LoopMode::fault : LoopMode::hold;
    fault_after_stop_ = false;
  }
}

bool ControlLoop::outside_zones() const noexcept {
  const ZoneGuard& z = config_.zones;
  std::array<double, 3> x{};
  z.forward(z.context, q_, x);
  const double m = z.margin_m;
  for (std::size_t i = 0; i < 3; ++i) {
    if (x[i] < z.workspace_min[i] - m || x[i] > z.workspace_max[i] + m) return true;
  }
  for (uint32_t k = 0; k < z.keep_out_count; ++k) {
    const ZoneGuard::Box& b = z.keep_out[k];
    bool inside = true;
    for (std::size_t i = 0; i < 3; ++i) inside = inside && x[i] > b.min[i] + m && x[i] < b.max[i] - m;
    if (inside) return true;
  }
  return false;
}

void ControlLoop::guard_zones() noexcept {
  if (!config_.zones.enabled || config_.zones.forward == nullptr) return;
  if (mode_ == LoopMode::estop || mode_ == LoopMode::fault) return;
  const bool outside = outside_zones();
  if (!zone_armed_) {
    zone_armed_ = !outside;  // an arm that starts outside may move back in
    return;
  }
  if (!outside || fault_after_stop_) return;
  flags_ |= kZoneStop;
  ++zone_stops_;
  zone_armed_ = false;
  cancelled_tag_ = active_tag_;
  if (mode_ == LoopMode::track || mode_ == LoopMode::stopping) {
    begin_stop();
    fault_after_stop_ = true;
  } else {
    mode_ = LoopMode::fault;  // pushed out while holding: nothing to decelerate
    remaining_ = 0;
  }
}

bool ControlLoop::at_rest(const JointArray& qd) noexcept {
  for (const double v : qd) {
    if (v != 0.0) return false;
  }
  return true;
}

void ControlLoop::next_reference() noexcept {
  Setpoint sample;
  // Discard samples of cancelled or superseded motions; bounded by the FIFO size. With none
  // announced (the motion streams on, its next start not yet taken) the FIFO is not read.
  while (remaining_ > 0 && fifos_.input.pop(sample)) {
    if (sample.motion_tag <= cancelled_tag_ || sample.motion_tag < active_tag_) continue;
    if (behind_ > 0 && remaining_ > 1) {
      // Its time went by while the loop held the velocity: the reference is already there.
      --behind_;
      --remaining_;
      index_ = sample.index;
      continue;
    }
    behind_ = 0;
    late_periods_ = 0;
    if (sample.arrival_ns != 0 && !acted_.estop) acted_ = {sample.arrival_ns, false};
    q_ref_ = sample.q;
    qd_ref_ = sample.qd;
    index_ = sample.index;
    if (--remaining_ == 0 && at_rest(sample.qd)) {
      // A motion ends at rest. A last announced sample that still moves is not an end: the
      // motion streams on, and its next samples, should they be late, are late samples.
      flags_ |= kMotionEnd;
      qd_ref_ = JointArray{};
      mode_ = LoopMode::hold;  // RT5: keep the last setpoint until the next start
    }
    return;
  }
  flags_ |= kUnderrun;
  ++underruns_;
  if (at_rest(qd_ref_)) return;  // a motion not begun, a live session waiting: hold
  if (late_periods_ < config_.late_sample_hold_periods) {
    // A late sample is no reason for a step: go on at the same velocity for a while.
    ++late_periods_;
    ++behind_;
    for (std::size_t i = 0; i < kJoints; ++i) q_ref_[i] += qd_ref_[i] * config_.period_s;
    return;
  }
  // Too late: this motion ends here, at rest on its path within the joint accelerations.
  flags_ |= kLateStop;
  ++late_sample_stops_;
  late_periods_ = 0;
  behind_ = 0;
  cancelled_tag_ = active_tag_;
  begin_stop();
}

void ControlLoop::discard_cancelled() noexcept {
  // Samples of a stopped or estopped motion would otherwise sit in front of the next motion's.
  // A bounded number per cycle keeps the cycle short; the FIFO empties within a few periods.
  for (int k = 0; k < kMaxDiscardPerCycle; ++k) {
    const Setpoint* front = fifos_.input.read_available() > 0 ? &fifos_.input.front() : nullptr;
    if (front == nullptr || front->motion_tag > cancelled_tag_) return;
    fifos_.input.pop();
  }
}

bool ControlLoop::check_fault() noexcept {
  for (std::size_t i = 0; i < kJoints; ++i) {
    const bool following = std::abs(q_ref_[i] - q_[i]) > config_.following_error_limit_rad;
    const bool range = q_[i] < config_.q_min[i] - config_.range_margin_rad ||
                       q_[i] > config_.q_max[i] + config_.range_margin_rad;
    if (following || range) return true;
  }
  return false;
}

JointArray ControlLoop::to_dac(const JointArray& u, DacArray& codes) const noexcept {
  JointArray applied{};
  for (std::size_t i = 0; i < kJoints; ++i) {
    const double code = std::clamp(std::nearbyint(u[i] * dac_scale_), -static_cast<double>(dac_max_code_),
                                   static_cast<double>(dac_max_code_));
    codes[i] = static_cast<int32_t>(code);
    applied[i] = code / dac_scale_;
  }
  return applied;
}

int64_t ControlLoop::estop_between_cycles(double since_period_s) noexcept {
  const uint32_t estops = fifos_.estop_requests.load(std::memory_order_acquire);
  if (estops == estop_seen_) return 0;
  estop_seen_ = estops;
  // Already in estop or fault, the last cycle wrote zero codes: nothing to do.
  const bool driving = mode_ != LoopMode::estop && mode_ != LoopMode::fault;
  handle_command(Command{CommandType::estop, 0, 0, 0.0});
  if (driving) {
    // What the next cycle does in estop, done now: no reference velocity, no integral, zero codes.
    pi_.reset();
    qd_ref_ = JointArray{};
    servo_.write_dac_now(DacArray{}, since_period_s);
  }
  return fifos_.estop_arrival_ns.load(std::memory_order_relaxed);
}

void ControlLoop::cycle(const CycleTiming& timing) noexcept {
  flags_ = timing.skipped_periods > 0 ? kDeadlineMiss : 0u;
  acted_ = Acted{};
  const uint32_t estops = fifos_.estop_requests.load(std::memory_order_acquire);
  if (estops != estop_seen_) {
    estop_seen_ = estops;
    acted_ = {fifos_.estop_arrival_ns.load(std::memory_order_relaxed), true};
    handle_command(Command{CommandType::estop, 0, 0, 0.0});
  }
  Command command;
  while (fifos_.command.pop(command)) {
    handle_command(command);
    ++commands_;
  }

  discard_cancelled();
  read_position();
  if (mode_ == LoopMode::track) {
    next_reference();
  } else if (mode_ == LoopMode::stopping) {
    advance_stop_ramp();
  }
  guard_zones();
  if ((mode_ == LoopMode::track || mode_ == LoopMode::hold || mode_ == LoopMode::stopping) && check_fault()) {
    mode_ = LoopMode::fault;
    cancelled_tag_ = active_tag_;
    remaining_ = 0;
  }

  JointArray u{};
  if (mode_ == LoopMode::estop || mode_ == LoopMode::fault) {
    pi_.reset();
    qd_ref_ = JointArray{};
  } else {
    bool saturated = false;
    JointArray feedforward{};
    for (std::size_t i = 0; i < kJoints; ++i) {
      // Within the joint limits, whatever the reference did: a jump of the reference
      // velocity (a sample after a gap, a stop) never becomes a spike of the command.
      const double a_max = config_.max_acceleration[i];
      const double acceleration =
          std::clamp((qd_ref_[i] - qd_ref_previous_[i]) / config_.period_s, -a_max, a_max);
      const double v_max = config_.max_velocity[i];
      feedforward[i] =
          std::clamp(qd_ref_[i], -v_max, v_max) + config_.acceleration_feedforward_s[i] * acceleration;
    }
    u = pi_.update(q_ref_, feedforward, q_, config_.period_s, saturated);
    if (saturated) flags_ |= kSaturated;
  }
  qd_ref_previous_ = qd_ref_;
  DacArray codes{};
  const JointArray applied = to_dac(u, codes);
  servo_.write_dac(codes);
  servo_.advance(config_.period_s);

  Measurement m;
  m.cycle = cycle_;
  m.t_s = static_cast<double>(cycle_) * config_.period_s;
  m.q_ref = q_ref_;
  m.qd_ref = qd_ref_;
  m.q = q_;
  m.u = applied;
  m.mode = mode_;
  m.motion_tag = active_tag_;
  m.index = index_;
  m.flags = flags_;
  m.wake_latency_ns = timing.wake_latency_ns;
  m.compute_ns = timing.previous_compute_ns;
  m.skipped_periods = timing.skipped_periods;
  m.commands = commands_;
  m.estops = estop_seen_;
  if (!fifos_.output.push(m)) ++output_overflows_;
  ++cycle_;
}

}  // namespace telerobot::rt
