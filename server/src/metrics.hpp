#pragma once
// Server counters for GET /metrics (Prometheus text format). Thread safe.
#include <array>
#include <atomic>
#include <cstdint>
#include <iosfwd>
#include <map>
#include <mutex>
#include <string>
#include <string_view>

#include "telerobot/control/types.hpp"

namespace telerobot::server {

class Metrics {
 public:
  std::atomic<int64_t> connections_open{0};
  std::atomic<uint64_t> connections_total{0};
  std::atomic<uint64_t> connections_refused{0};
  std::atomic<uint64_t> connections_evicted{0};
  std::atomic<uint64_t> accept_backoffs{0};
  std::atomic<int64_t> streams_open{0};
  std::atomic<uint64_t> ws_messages_sent{0};
  std::atomic<uint64_t> ws_messages_dropped{0};
  std::atomic<uint64_t> ws_bytes_sent{0};
  std::atomic<uint64_t> ws_messages_received{0};
  std::atomic<uint64_t> ws_messages_too_large{0};
  // Batched telemetry sends (send_batch.hpp): io_uring_enter calls, and the sends they carried.
  std::atomic<uint64_t> ws_send_batches{0};
  std::atomic<uint64_t> ws_batched_sends{0};
  std::atomic<uint64_t> telemetry_samples_in{0};
  std::atomic<uint64_t> watchdog_trips{0};
  // The disk's reads (disk_pool.hpp): queued and running, and the oldest one's wait, seconds.
  std::atomic<uint64_t> disk_reads_waiting{0};
  std::atomic<double> disk_read_wait_s{0.0};
  // The MQTT publisher (mqtt_publisher.hpp); rendered only when it is configured.
  std::atomic<bool> mqtt_enabled{false};
  std::atomic<int64_t> mqtt_connected{0};
  std::atomic<uint64_t> mqtt_connections{0};
  std::atomic<uint64_t> mqtt_messages_published{0};
  std::atomic<uint64_t> mqtt_dropped_queue_full{0};
  std::atomic<uint64_t> mqtt_dropped_broker_slow{0};
  std::atomic<uint64_t> mqtt_dropped_offline{0};

  void count_request(int status);
  // How long Api::handle took for one request of `route_class` (see route_class() in
  // api.cpp), seconds: parsing, authorization, the controller call, building the answer;
  // not the network.
  void observe_request_duration(std::string_view route_class, double seconds);
  std::string render(const control::LoopMetrics& loop) const;

  // Upper bounds of the latency histogram's buckets, seconds (+Inf is implicit).
  static constexpr std::array<double, 12> kDurationBuckets_s{0.0001, 0.00025, 0.0005, 0.001, 0.0025, 0.005,
                                                             0.01,   0.025,   0.05,   0.1,   0.25,   1.0};

 private:
  struct Histogram {
    std::array<uint64_t, kDurationBuckets_s.size()> buckets{};  // not cumulative
    uint64_t count = 0;
    double sum_s = 0.0;
  };
  void render_durations(std::ostringstream& o) const;

  mutable std::mutex mutex_;
  std::map<int, uint64_t> requests_by_status_;
  std::map<std::string, Histogram, std::less<>> durations_;
};

}  // namespace telerobot::server
