#pragma once
// The paper's FIFOs (FIFO_CMD, FIFO_INPUT, FIFO_OUTPUT) as fixed-capacity lock-free
// single-producer/single-consumer queues. The non-real-time side owns one end of each,
// the periodic thread the other; neither ever blocks or allocates.
#include <atomic>
#include <boost/lockfree/spsc_queue.hpp>
#include <cstddef>

#include "telerobot/rt/types.hpp"

namespace telerobot::rt {

template <class T, std::size_t Capacity>
using Fifo = boost::lockfree::spsc_queue<T, boost::lockfree::capacity<Capacity>>;

inline constexpr std::size_t kCommandCapacity = 64;
inline constexpr std::size_t kInputCapacity = 4096;    // 4.1 s of samples at 1 kHz
inline constexpr std::size_t kOutputCapacity = 16384;  // 16 s of measurements at 1 kHz

// The three queues between the two sides. Large (storage is inline): allocate it once,
// before the loop starts, and keep it at a fixed address.
struct LoopFifos {
  Fifo<Command, kCommandCapacity> command;
  Fifo<Setpoint, kInputCapacity> input;
  Fifo<Measurement, kOutputCapacity> output;
  // The emergency-stop line: any thread may raise it (increment) without going through the
  // single-producer command FIFO, so an estop never waits behind anything.
  std::atomic<uint32_t> estop_requests{0};
  // CLOCK_MONOTONIC ns of the latest estop request's arrival, stored before the count is raised.
  std::atomic<int64_t> estop_arrival_ns{0};
};

// Raises the estop line (any thread, no lock) and wakes the periodic thread should it be
// sleeping to its next period: it zeroes the D/A codes at once, not at that period
// (RtThread). `arrival_ns` (CLOCK_MONOTONIC) is when the request came; 0 leaves it unrecorded.
// One system call (a futex wake); never blocks. @note safe from any thread.
void raise_estop(LoopFifos& fifos, int64_t arrival_ns) noexcept;

}  // namespace telerobot::rt
