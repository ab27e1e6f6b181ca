#include "metrics.hpp"

#include <sstream>

namespace telerobot::server {

void Metrics::count_request(int status) {
  std::lock_guard lock(mutex_);
  ++requests_by_status_[status];
}

void Metrics::observe_request_duration(std::string_view route_class, double seconds) {
  std::lock_guard lock(mutex_);
  auto it = durations_.find(route_class);
  if (it == durations_.end()) it = durations_.emplace(std::string(route_class), Histogram{}).first;
  Histogram& h = it->second;
  for (std::size_t i = 0; i < kDurationBuckets_s.size(); ++i) {
    if (seconds <= kDurationBuckets_s[i]) {
      ++h.buckets[i];
      break;
    }
  }
  ++h.count;
  h.sum_s += seconds;
}

namespace {
void family(std::ostringstream& o, const char* name, const char* type, const char* help) {
  o << "# HELP " << name << ' ' << help << "\n# TYPE " << name << ' ' << type << '\n';
}
void quantiles(std::ostringstream& o, const char* name, const char* help, const control::Percentiles& p) {
  family(o, name, "gauge", help);
  o << name << "{quantile=\"0.5\"} " << p.p50 << '\n'
    << name << "{quantile=\"0.99\"} " << p.p99 << '\n'
    << name << "{quantile=\"0.999\"} " << p.p999 << '\n'
    << name << "{quantile=\"1\"} " << p.max << '\n';
}
}  // namespace

// Prometheus wants cumulative buckets; caller holds mutex_.
void Metrics::render_durations(std::ostringstream& o) const {
  family(o, "telerobot_http_request_duration_seconds", "histogram",
         "Time to handle an HTTP request (parse, authorize, controller call, answer), by route class.");
  for (const auto& [route, h] : durations_) {
    uint64_t cumulative = 0;
    for (std::size_t i = 0; i < kDurationBuckets_s.size(); ++i) {
      cumulative += h.buckets[i];
      o << "telerobot_http_request_duration_seconds_bucket{route=\"" << route << "\",le=\""
        << kDurationBuckets_s[i] << "\"} " << cumulative << '\n';
    }
    o << "telerobot_http_request_duration_seconds_bucket{route=\"" << route << "\",le=\"+Inf\"} " << h.count
      << '\n';
    o << "telerobot_http_request_duration_seconds_sum{route=\"" << route << "\"} " << h.sum_s << '\n';
    o << "telerobot_http_request_duration_seconds_count{route=\"" << route << "\"} " << h.count << '\n';
  }
}

std::string Metrics::render(const control::LoopMetrics& loop) const {
  std::ostringstream o;
  o.precision(9);
  family(o, "telerobot_control_period_seconds", "gauge", "Control period of the real-time loop.");
  o << "telerobot_control_period_seconds " << loop.period_s << '\n';
  family(o, "telerobot_control_cycles_total", "counter", "Control cycles run.");
  o << "telerobot_control_cycles_total " << loop.cycles << '\n';
  family(o, "telerobot_control_deadline_misses_total", "counter",
         "Cycles that woke more than a period late.");
  o << "telerobot_control_deadline_misses_total " << loop.deadline_misses << '\n';
  family(o, "telerobot_control_skipped_periods_total", "counter", "Periods skipped after overruns.");
  o << "telerobot_control_skipped_periods_total " << loop.skipped_periods << '\n';
  family(o, "telerobot_control_underruns_total", "counter", "Tracking cycles without a ready input sample.");
  o << "telerobot_control_underruns_total " << loop.underruns << '\n';
  family(o, "telerobot_control_late_sample_stops_total", "counter",
         "Motions ended in a controlled stop because their samples came too late.");
  o << "telerobot_control_late_sample_stops_total " << loop.late_sample_stops << '\n';
  family(o, "telerobot_record_failures_total", "counter",
         "Motions whose record could not be written to its end (the disk full, an I/O error).");
  o << "telerobot_record_failures_total " << loop.record_failures << '\n';
  family(o, "telerobot_record_summaries_waiting", "gauge",
         "Ended motions' summaries and record removals waiting for the disk of the data directory.");
  o << "telerobot_record_summaries_waiting " << loop.summaries_waiting << '\n';
  family(o, "telerobot_record_disk_wait_seconds", "gauge",
         "How long the oldest of them has waited: more than a second means the disk stalled.");
  o << "telerobot_record_disk_wait_seconds " << loop.summaries_oldest_wait_s << '\n';
  family(o, "telerobot_disk_reads_waiting", "gauge",
         "Reads of the console's files and of records queued or running on the disk's threads.");
  o << "telerobot_disk_reads_waiting " << disk_reads_waiting.load() << '\n';
  family(o, "telerobot_disk_read_wait_seconds", "gauge",
         "How long the oldest of them has waited: more than a second means the disk stalled.");
  o << "telerobot_disk_read_wait_seconds " << disk_read_wait_s.load() << '\n';
  family(o, "telerobot_plant_warnings_total", "counter", "Warnings of the simulated arm's physics (MuJoCo).");
  o << "telerobot_plant_warnings_total " << loop.plant_warnings << '\n';
  family(o, "telerobot_plant_errors_total", "counter", "Errors of the simulated arm's physics (MuJoCo).");
  o << "telerobot_plant_errors_total " << loop.plant_errors << '\n';
  family(o, "telerobot_control_realtime_scheduling", "gauge", "1 when SCHED_FIFO and mlockall took effect.");
  o << "telerobot_control_realtime_scheduling " << (loop.realtime_scheduling ? 1 : 0) << '\n';
  quantiles(o, "telerobot_control_wake_latency_microseconds", "Loop wake-up latency over the recent window.",
            loop.wake_latency_us);
  quantiles(o, "telerobot_control_compute_microseconds", "Loop compute time over the recent window.",
            loop.compute_us);
  quantiles(o, "telerobot_increment_to_cycle_microseconds",
            "From an increment the arm waited for reaching the controller to the end of the cycle that "
            "executed its first sample, since start.",
            loop.increment_to_cycle_us);
  family(o, "telerobot_increment_to_cycle_samples_total", "counter", "Increments timed to the cycle.");
  o << "telerobot_increment_to_cycle_samples_total " << loop.increment_to_cycle_samples << '\n';
  quantiles(o, "telerobot_estop_to_cycle_microseconds",
            "From an estop request reaching the controller to the servo commands zeroed (between "
            "cycles while the loop sleeps, else by the end of the cycle that took it), since start.",
            loop.estop_to_cycle_us);
  family(o, "telerobot_estop_to_cycle_samples_total", "counter", "Estops timed to the cycle.");
  o << "telerobot_estop_to_cycle_samples_total " << loop.estop_to_cycle_samples << '\n';
  family(o, "telerobot_estops_between_cycles_total", "counter",
         "Estops acted on at once while the loop slept, not at its next period.");
  o << "telerobot_estops_between_cycles_total " << loop.estops_between_cycles << '\n';

  family(o, "telerobot_connections_open", "gauge", "Open TCP connections.");
  o << "telerobot_connections_open " << connections_open.load() << '\n';
  family(o, "telerobot_connections_total", "counter", "Accepted TCP connections.");
  o << "telerobot_connections_total " << connections_total.load() << '\n';
  family(o, "telerobot_connections_refused_total", "counter",
         "Connections closed at accept: every connection under a cap had authenticated.");
  o << "telerobot_connections_refused_total " << connections_refused.load() << '\n';
  family(o, "telerobot_connections_evicted_total", "counter",
         "Unauthenticated connections closed to make room for new ones.");
  o << "telerobot_connections_evicted_total " << connections_evicted.load() << '\n';
  family(o, "telerobot_accept_backoffs_total", "counter", "Times accepting paused: out of file descriptors.");
  o << "telerobot_accept_backoffs_total " << accept_backoffs.load() << '\n';
  family(o, "telerobot_streams_open", "gauge", "Open WebSocket streams.");
  o << "telerobot_streams_open " << streams_open.load() << '\n';
  family(o, "telerobot_stream_messages_sent_total", "counter", "WebSocket messages written to clients.");
  o << "telerobot_stream_messages_sent_total " << ws_messages_sent.load() << '\n';
  family(o, "telerobot_stream_messages_dropped_total", "counter",
         "Telemetry messages dropped for slow clients.");
  o << "telerobot_stream_messages_dropped_total " << ws_messages_dropped.load() << '\n';
  family(o, "telerobot_stream_send_batches_total", "counter",
         "System calls (io_uring_enter) that carried batched telemetry sends (stream.batched_sends).");
  o << "telerobot_stream_send_batches_total " << ws_send_batches.load() << '\n';
  family(o, "telerobot_stream_batched_sends_total", "counter",
         "Telemetry sends (TLS records) that went in those system calls.");
  o << "telerobot_stream_batched_sends_total " << ws_batched_sends.load() << '\n';
  family(o, "telerobot_stream_bytes_sent_total", "counter", "WebSocket payload bytes written.");
  o << "telerobot_stream_bytes_sent_total " << ws_bytes_sent.load() << '\n';
  family(o, "telerobot_stream_messages_received_total", "counter", "WebSocket messages received.");
  o << "telerobot_stream_messages_received_total " << ws_messages_received.load() << '\n';
  family(o, "telerobot_stream_messages_too_large_total", "counter",
         "Client messages over limits.max_ws_message_bytes (each closed its stream with 1009).");
  o << "telerobot_stream_messages_too_large_total " << ws_messages_too_large.load() << '\n';
  family(o, "telerobot_telemetry_samples_total", "counter",
         "Telemetry samples received from the controller.");
  o << "telerobot_telemetry_samples_total " << telemetry_samples_in.load() << '\n';
  family(o, "telerobot_watchdog_trips_total", "counter", "Times the live-increment watchdog halted the arm.");
  o << "telerobot_watchdog_trips_total " << watchdog_trips.load() << '\n';
  if (mqtt_enabled) {
    family(o, "telerobot_mqtt_connected", "gauge", "1 while connected to the MQTT broker.");
    o << "telerobot_mqtt_connected " << mqtt_connected.load() << '\n';
    family(o, "telerobot_mqtt_connections_total", "counter", "Connections made to the MQTT broker.");
    o << "telerobot_mqtt_connections_total " << mqtt_connections.load() << '\n';
    family(o, "telerobot_mqtt_messages_published_total", "counter",
           "MQTT messages handed to the client library.");
    o << "telerobot_mqtt_messages_published_total " << mqtt_messages_published.load() << '\n';
    family(o, "telerobot_mqtt_messages_dropped_total", "counter",
           "MQTT messages dropped: the publisher's queue was full, the broker had not taken the ones before, "
           "or no broker was connected.");
    o << "telerobot_mqtt_messages_dropped_total{reason=\"queue_full\"} " << mqtt_dropped_queue_full.load()
      << '\n'
      << "telerobot_mqtt_messages_dropped_total{reason=\"broker_slow\"} " << mqtt_dropped_broker_slow.load()
      << '\n'
      << "telerobot_mqtt_messages_dropped_total{reason=\"offline\"} " << mqtt_dropped_offline.load() << '\n';
  }
  family(o, "telerobot_http_requests_total", "counter", "HTTP requests answered, by status.");
  std::lock_guard lock(mutex_);
  for (const auto& [status, n] : requests_by_status_)
    o << "telerobot_http_requests_total{status=\"" << status << "\"} " << n << '\n';
  render_durations(o);
  return o.str();
}

}  // namespace telerobot::server
