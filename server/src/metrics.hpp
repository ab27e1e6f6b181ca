#pragma once
// Server counters for GET /metrics (Prometheus text format). Thread safe.
#include <atomic>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>

#include "telerobot/control/types.hpp"

namespace telerobot::server {

class Metrics {
 public:
  std::atomic<int64_t> connections_open{0};
  std::atomic<uint64_t> connections_total{0};
  std::atomic<uint64_t> connections_refused{0};
  std::atomic<int64_t> streams_open{0};
  std::atomic<uint64_t> ws_messages_sent{0};
  std::atomic<uint64_t> ws_messages_dropped{0};
  std::atomic<uint64_t> ws_bytes_sent{0};
  std::atomic<uint64_t> ws_messages_received{0};
  std::atomic<uint64_t> telemetry_samples_in{0};
  std::atomic<uint64_t> watchdog_trips{0};

  void count_request(int status);
  std::string render(const control::LoopMetrics& loop) const;

 private:
  mutable std::mutex mutex_;
  std::map<int, uint64_t> requests_by_status_;
};

}  // namespace telerobot::server
