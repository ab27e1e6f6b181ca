#include "telerobot/rt/loop_stats.hpp"

namespace telerobot::rt {

double MicrosecondHistogram::quantile_us(double q) const noexcept {
  const uint64_t total = count();
  if (total == 0) return 0.0;
  if (q >= 1.0) return max_us();
  const auto target = static_cast<uint64_t>(q * static_cast<double>(total));
  uint64_t seen = 0;
  for (std::size_t i = 0; i < kBins; ++i) {
    seen += bins_[i].load(std::memory_order_relaxed);
    if (seen > target) return i + 1 == kBins ? max_us() : static_cast<double>(i + 1);
  }
  return max_us();
}

void MicrosecondHistogram::clear() noexcept {
  for (auto& bin : bins_) bin.store(0, std::memory_order_relaxed);
  max_ns_.store(0, std::memory_order_relaxed);
  count_.store(0, std::memory_order_relaxed);
}

}  // namespace telerobot::rt
