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
};

}  // namespace telerobot::rt
