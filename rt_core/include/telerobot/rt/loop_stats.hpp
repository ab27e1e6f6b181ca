#pragma once
// Timing statistics of the periodic thread, written by the loop with relaxed atomics and
// read by anyone. Fixed-size histograms: nothing allocates.
#include <array>
#include <atomic>
#include <cstdint>

namespace telerobot::rt {

// 1 µs bins up to 4 ms, then one overflow bin.
class MicrosecondHistogram {
 public:
  static constexpr std::size_t kBins = 4001;

  // @note real-time safe.
  void add(int64_t ns) noexcept {
    const int64_t us = ns < 0 ? 0 : ns / 1000;
    const std::size_t bin = us >= static_cast<int64_t>(kBins - 1) ? kBins - 1 : static_cast<std::size_t>(us);
    bins_[bin].fetch_add(1, std::memory_order_relaxed);
    int64_t seen = max_ns_.load(std::memory_order_relaxed);
    while (ns > seen && !max_ns_.compare_exchange_weak(seen, ns, std::memory_order_relaxed)) {
    }
    count_.fetch_add(1, std::memory_order_relaxed);
  }

  // Upper edge of the bin holding quantile `q` (0..1), in µs; the maximum for q >= 1.
  double quantile_us(double q) const noexcept;
  double max_us() const noexcept {
    return static_cast<double>(max_ns_.load(std::memory_order_relaxed)) / 1000.0;
  }
  uint64_t count() const noexcept { return count_.load(std::memory_order_relaxed); }
  void clear() noexcept;

 private:
  std::array<std::atomic<uint64_t>, kBins> bins_{};
  std::atomic<int64_t> max_ns_{0};
  std::atomic<uint64_t> count_{0};
};

struct LoopStats {
  std::atomic<uint64_t> cycles{0};
  std::atomic<uint64_t> deadline_misses{0};  // cycles that woke more than a period late
  std::atomic<uint64_t> skipped_periods{0};  // periods dropped instead of caught up
  MicrosecondHistogram wake_latency;
  MicrosecondHistogram compute;
  // From a request's arrival at the controller to its D/A command written: an increment the
  // arm waited for, to the end of the cycle that executes its first sample; an estop, to its
  // zero codes, written between cycles when it comes while the loop sleeps (RtThread), else
  // by the end of the cycle that takes it.
  MicrosecondHistogram increment_to_cycle;
  MicrosecondHistogram estop_to_cycle;
  std::atomic<uint64_t> estops_between_cycles{0};  // estops acted on while the loop slept
};

}  // namespace telerobot::rt
