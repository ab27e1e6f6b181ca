#pragma once
// The boundary between control code and the arm: encoder counts in, D/A codes out.
// Real servo hardware implements the same interface as the simulated arm.
#include "telerobot/rt/types.hpp"

namespace telerobot::rt {

class ServoInterface {
 public:
  virtual ~ServoInterface() = default;
  // @note real-time safe. Latch the pulse counters.
  virtual void read_counts(CountArray& counts) noexcept = 0;
  // @note real-time safe. Write signed codes to the D/A converters (velocity commands).
  virtual void write_dac(const DacArray& codes) noexcept = 0;
  // @note real-time safe. Let one control period pass. Hardware does nothing here (time
  // passes by itself); a simulation integrates its physics over `period_s`.
  virtual void advance(double period_s) noexcept { (void)period_s; }
  // @note real-time safe. Write D/A codes between two periods, `since_period_s` after the
  // period that began with the last write_dac(): an estop that does not wait for the next
  // period. Hardware writes them now, as write_dac() does; a simulation, which integrated that
  // period ahead in advance(), integrates it again with the codes in force from that instant.
  virtual void write_dac_now(const DacArray& codes, double since_period_s) noexcept {
    (void)since_period_s;
    write_dac(codes);
  }
};

}  // namespace telerobot::rt
