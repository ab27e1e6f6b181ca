#pragma once
// telerobotd's settings (config/telerobot.json, documented in config/telerobot.md).
// Relative paths in the file are taken from the repository root, the parent of the
// config file's directory.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace telerobot::server {

struct LimitsConfig {
  std::size_t max_body_bytes = 64 * 1024;
  std::size_t max_ws_message_bytes = 64 * 1024;
  int max_json_depth = 32;
  std::size_t max_header_bytes = 8 * 1024;
  // TLS handshake, and every read of a connection that has not yet authenticated.
  double handshake_timeout_s = 5.0;
  double idle_timeout_s = 60.0;  // HTTP keep-alive; WebSocket: no pong within this closes
  std::size_t max_connections_per_address = 64;
  std::size_t max_connections = 1000;  // in all; the fd limit is raised to fit
  int planner_threads = 1;             // the worker for plans and motion starts
  std::size_t max_queued_jobs = 4;     // more waiting plans: 503 busy
  double commands_per_s = 20.0;        // per identity, token bucket
  double command_burst = 40.0;
  double increments_per_s = 500.0;
  double increment_burst = 500.0;
  int login_failures_per_minute = 10;  // per address; more answer 429
};

struct StreamConfig {
  double default_rate_hz = 50.0;
  double min_rate_hz = 1.0;        // subscribe rates are clamped to [min_rate_hz, control rate]
  double flush_interval_s = 0.02;  // a telemetry message at most this often per client
  std::size_t send_buffer_limit_bytes = 256 * 1024;
  int socket_send_buffer_bytes = 64 * 1024;  // 0 keeps the kernel's autotuning
  bool batched_sends = true;  // telemetry sends through io_uring, many in one system call (send_batch.hpp)
};

// Publishing to an MQTT broker (API.md "MQTT"); off while `url` is empty.
struct MqttConfig {
  std::string url;                // mqtt://HOST:PORT or mqtts://HOST:PORT
  std::string robot_id;           // topic level; empty: the robot config's name
  std::filesystem::path ca_file;  // mqtts: the broker's CA; empty: the system's
  std::string console_url;        // announced in `info`; empty: this server's own https://BIND:PORT/
  double telemetry_rate_hz = 50.0;
  int keepalive_s = 10;               // the broker sends the last will after 1.5 keep-alives of silence
  std::size_t queue_messages = 1024;  // telemetry messages waiting to be published; more are dropped
};

struct ServerConfig {
  std::filesystem::path config_file;
  std::filesystem::path root;  // repository root
  std::string bind = "127.0.0.1";
  unsigned short port = 8443;
  int io_threads = 2;
  std::vector<std::string> allowed_origins;   // besides the server's own
  std::filesystem::path cert_file, key_file;  // empty: generate a local CA in data_dir/tls
  std::filesystem::path robot_config = "config/robot.json";
  std::filesystem::path web_root = "web";
  std::filesystem::path data_dir = "data";
  std::filesystem::path token_file;  // optional
  double session_ttl_s = 12 * 3600.0;
  double default_lease_s = 30.0;
  double max_lease_s = 600.0;
  LimitsConfig limits;
  StreamConfig stream;
  MqttConfig mqtt;
  double approach_speed_m_s = 1e9;  // motion.approach_speed_m_s; the motion's own velocity caps it
  double watchdog_timeout_s = 0.5;
  bool watchdog_stops_high_level = false;
  std::size_t record_retention = 200;
  uint64_t record_retention_bytes = 2ull << 30;
  uint64_t record_max_bytes = 1ull << 30;  // one record (a live session's grows while it runs)
  std::size_t max_queued_increments = 256;
  std::size_t max_sessions = 1000;  // browser sessions; the oldest goes first
  int rt_priority = 80;
  int rt_cpu = -1;
  bool rt_require = false;
  std::string log_level = "info";

  // Throws telerobot::Error(invalid) naming the file and the field.
  static ServerConfig load(const std::filesystem::path& file);
  std::filesystem::path resolve(const std::filesystem::path& p) const;
};

}  // namespace telerobot::server
