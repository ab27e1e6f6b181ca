#pragma once
// One control cycle of the local controller (the paper's RT3-RT5), independent of the
// clock that drives it: the wall-clock periodic thread (RtThread) and lockstep runs call
// the same cycle().
#include <cstdint>

#include "telerobot/rt/fifo.hpp"
#include "telerobot/rt/loop_config.hpp"
#include "telerobot/rt/pi_controller.hpp"
#include "telerobot/rt/servo_interface.hpp"

namespace telerobot::rt {

struct CycleTiming {
  int32_t wake_latency_ns = 0;
  int32_t previous_compute_ns = 0;
  uint32_t skipped_periods = 0;
};

class ControlLoop {
 public:
  // Configuration time: may be slow, never called from the loop.
  ControlLoop(const LoopConfig& config, ServoInterface& servo, LoopFifos& fifos);

  // Latches the encoders and holds where the arm is. Call before the first cycle.
  void initialise() noexcept;

  // One period: commands, one input sample, encoders, PI, D/A, measurement out.
  // @note real-time safe: no allocation, no locks, no system calls.
  void cycle(const CycleTiming& timing) noexcept;

  LoopMode mode() const noexcept { return mode_; }
  uint64_t cycles() const noexcept { return cycle_; }
  uint64_t underruns() const noexcept { return underruns_; }
  uint64_t output_overflows() const noexcept { return output_overflows_; }
  // Motions ended in a controlled stop because their samples came too late.
  uint64_t late_sample_stops() const noexcept { return late_sample_stops_; }
  // Times the measured end effector left the safety zones.
  uint64_t zone_stops() const noexcept { return zone_stops_; }
  // The request the last cycle acted on first (an estop, or the first sample of an increment
  // the arm waited for): its arrival (CLOCK_MONOTONIC ns, 0: none). The wall-clock driver
  // times it; lockstep ignores it.
  struct Acted {
    int64_t arrival_ns = 0;
    bool estop = false;
  };
  Acted acted() const noexcept { return acted_; }

  // Between two cycles (the periodic thread, woken by raise_estop()): an estop raised since the
  // loop last looked is acted on now. The loop goes to estop and the D/A codes to zero at once
  // (ServoInterface::write_dac_now, `since_period_s` after the current period began), as the
  // next cycle would have done up to a period later (in estop or fault already, the codes are
  // zero and nothing is written). Returns the request's arrival (ns, as acted()), 0 when none
  // was raised. @note real-time safe: no allocation, lock or system call.
  int64_t estop_between_cycles(double since_period_s) noexcept;
  // The estop line the periodic thread sleeps on, and the count of it this loop has acted on.
  const std::atomic<uint32_t>& estop_line() const noexcept { return fifos_.estop_requests; }
  uint32_t estops_seen() const noexcept { return estop_seen_; }
  const JointArray& setpoint() const noexcept { return q_ref_; }

 private:
  void handle_command(const Command& command) noexcept;
  void begin_stop() noexcept;
  void next_reference() noexcept;
  static bool at_rest(const JointArray& qd) noexcept;
  void advance_stop_ramp() noexcept;
  void read_position() noexcept;
  void discard_cancelled() noexcept;
  static constexpr int kMaxDiscardPerCycle = 512;
  bool check_fault() noexcept;
  bool outside_zones() const noexcept;
  void guard_zones() noexcept;
  JointArray to_dac(const JointArray& u, DacArray& codes) const noexcept;

  LoopConfig config_;
  ServoInterface& servo_;
  LoopFifos& fifos_;
  PiController pi_;
  double count_to_rad_ = 0.0;
  double dac_scale_ = 0.0;  // codes per rad/s
  int32_t dac_max_code_ = 0;

  LoopMode mode_ = LoopMode::hold;
  uint64_t cycle_ = 0;
  uint32_t active_tag_ = 0;
  uint32_t cancelled_tag_ = 0;  // samples of this tag or older are discarded
  uint64_t remaining_ = 0;      // samples of the active motion still to consume
  uint32_t index_ = 0;
  uint32_t flags_ = 0;
  JointArray q_{};
  JointArray q_ref_{};
  JointArray qd_ref_{};
  JointArray qd_ref_previous_{};
  JointArray stop_deceleration_{};  // rad/s^2 per joint during a controlled stop
  uint32_t estop_seen_ = 0;
  Acted acted_{};
  uint32_t commands_ = 0;
  uint64_t underruns_ = 0;
  uint64_t output_overflows_ = 0;
  uint32_t late_periods_ = 0;  // consecutive periods without a sample while moving
  uint32_t behind_ = 0;        // samples whose time the loop spent holding the velocity
  uint64_t late_sample_stops_ = 0;
  bool zone_armed_ = false;        // the point has been inside the zones since the last trip
  bool fault_after_stop_ = false;  // the controlled stop under way ends in fault
  uint64_t zone_stops_ = 0;
};

}  // namespace telerobot::rt
