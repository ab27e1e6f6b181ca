#include "server_config.hpp"

#include <fstream>
#include <nlohmann/json.hpp>

#include "telerobot/error.hpp"

namespace telerobot::server {
namespace {

using nlohmann::json;

[[noreturn]] void bad(const std::filesystem::path& file, const std::string& field, const std::string& why) {
  throw Error(ErrorKind::invalid, "bad_config", file.string() + ": " + field + ": " + why);
}

// Reads `obj[key]` into `out` when present; the type must match.
template <typename T>
void read(const json& obj, const char* key, T& out, const std::filesystem::path& file,
          const std::string& where) {
  auto it = obj.find(key);
  if (it == obj.end() || it->is_null()) return;
  try {
    out = it->get<T>();
  } catch (const json::exception&) {
    bad(file, where + key, "has the wrong type");
  }
}

void read_path(const json& obj, const char* key, std::filesystem::path& out,
               const std::filesystem::path& file, const std::string& where) {
  std::string s;
  read(obj, key, s, file, where);
  if (!s.empty()) out = s;
}

const json& section(const json& doc, const char* key, const std::filesystem::path& file) {
  static const json kEmpty = json::object();
  auto it = doc.find(key);
  if (it == doc.end()) return kEmpty;
  if (!it->is_object()) bad(file, key, "must be an object");
  return *it;
}

}  // namespace

std::filesystem::path ServerConfig::resolve(const std::filesystem::path& p) const {
  if (p.empty() || p.is_absolute()) return p;
  return root / p;
}

ServerConfig ServerConfig::load(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw Error(ErrorKind::invalid, "bad_config", "cannot open config file " + file.string());
  json doc;
  try {
    doc = json::parse(in);
  } catch (const json::exception& e) {
    bad(file, "(document)", std::string("is not valid JSON: ") + e.what());
  }
  if (!doc.is_object()) bad(file, "(document)", "must be a JSON object");

  ServerConfig c;
  c.config_file = std::filesystem::absolute(file);
  c.root = c.config_file.parent_path().parent_path();

  const json& srv = section(doc, "server", file);
  read(srv, "bind", c.bind, file, "server.");
  int port = c.port;
  read(srv, "port", port, file, "server.");
  if (port < 0 || port > 65535) bad(file, "server.port", "must be 0..65535");
  c.port = static_cast<unsigned short>(port);
  read(srv, "io_threads", c.io_threads, file, "server.");
  if (c.io_threads < 1 || c.io_threads > 64) bad(file, "server.io_threads", "must be 1..64");
  read(srv, "allowed_origins", c.allowed_origins, file, "server.");
  read_path(srv, "cert_file", c.cert_file, file, "server.");
  read_path(srv, "key_file", c.key_file, file, "server.");
  read(srv, "log_level", c.log_level, file, "server.");

  const json& paths = section(doc, "paths", file);
  read_path(paths, "robot_config", c.robot_config, file, "paths.");
  read_path(paths, "web_root", c.web_root, file, "paths.");
  read_path(paths, "data_dir", c.data_dir, file, "paths.");

  const json& auth = section(doc, "auth", file);
  read_path(auth, "token_file", c.token_file, file, "auth.");
  read(auth, "session_ttl_s", c.session_ttl_s, file, "auth.");
  read(auth, "login_failures_per_minute", c.limits.login_failures_per_minute, file, "auth.");
  read(auth, "max_sessions", c.max_sessions, file, "auth.");
  if (c.max_sessions < 1) bad(file, "auth.max_sessions", "must be at least 1");

  const json& lock = section(doc, "lock", file);
  read(lock, "default_lease_s", c.default_lease_s, file, "lock.");
  read(lock, "max_lease_s", c.max_lease_s, file, "lock.");
  if (!(c.default_lease_s > 0) || !(c.max_lease_s >= c.default_lease_s))
    bad(file, "lock", "need 0 < default_lease_s <= max_lease_s");

  const json& lim = section(doc, "limits", file);
  auto& l = c.limits;
  read(lim, "max_body_bytes", l.max_body_bytes, file, "limits.");
  read(lim, "max_ws_message_bytes", l.max_ws_message_bytes, file, "limits.");
  read(lim, "max_json_depth", l.max_json_depth, file, "limits.");
  read(lim, "max_header_bytes", l.max_header_bytes, file, "limits.");
  read(lim, "handshake_timeout_s", l.handshake_timeout_s, file, "limits.");
  read(lim, "idle_timeout_s", l.idle_timeout_s, file, "limits.");
  read(lim, "max_connections_per_address", l.max_connections_per_address, file, "limits.");
  read(lim, "max_connections", l.max_connections, file, "limits.");
  read(lim, "planner_threads", l.planner_threads, file, "limits.");
  read(lim, "max_queued_jobs", l.max_queued_jobs, file, "limits.");
  read(lim, "max_queued_increments", c.max_queued_increments, file, "limits.");
  if (l.max_connections_per_address < 1 || l.max_connections < l.max_connections_per_address)
    bad(file, "limits.max_connections", "need 1 <= max_connections_per_address <= max_connections");
  if (l.planner_threads < 1 || l.planner_threads > 16) bad(file, "limits.planner_threads", "must be 1..16");
  if (c.max_queued_increments < 1) bad(file, "limits.max_queued_increments", "must be at least 1");
  read(lim, "commands_per_s", l.commands_per_s, file, "limits.");
  read(lim, "command_burst", l.command_burst, file, "limits.");
  read(lim, "increments_per_s", l.increments_per_s, file, "limits.");
  read(lim, "increment_burst", l.increment_burst, file, "limits.");
  if (l.max_json_depth < 2) bad(file, "limits.max_json_depth", "must be at least 2");
  if (!(l.handshake_timeout_s > 0) || !(l.idle_timeout_s > 0)) bad(file, "limits", "timeouts must be > 0");

  const json& st = section(doc, "stream", file);
  read(st, "default_rate_hz", c.stream.default_rate_hz, file, "stream.");
  read(st, "min_rate_hz", c.stream.min_rate_hz, file, "stream.");
  if (!(c.stream.min_rate_hz > 0) || !(c.stream.default_rate_hz >= c.stream.min_rate_hz))
    bad(file, "stream.min_rate_hz", "need 0 < min_rate_hz <= default_rate_hz");
  read(st, "flush_interval_s", c.stream.flush_interval_s, file, "stream.");
  read(st, "send_buffer_limit_bytes", c.stream.send_buffer_limit_bytes, file, "stream.");
  read(st, "socket_send_buffer_bytes", c.stream.socket_send_buffer_bytes, file, "stream.");
  read(st, "batched_sends", c.stream.batched_sends, file, "stream.");
  if (!(c.stream.default_rate_hz > 0)) bad(file, "stream.default_rate_hz", "must be > 0");

  const json& mo = section(doc, "motion", file);
  read(mo, "approach_speed_m_s", c.approach_speed_m_s, file, "motion.");
  if (!(c.approach_speed_m_s > 0)) bad(file, "motion.approach_speed_m_s", "must be > 0");

  const json& wd = section(doc, "watchdog", file);
  read(wd, "timeout_s", c.watchdog_timeout_s, file, "watchdog.");
  read(wd, "stops_high_level", c.watchdog_stops_high_level, file, "watchdog.");
  if (!(c.watchdog_timeout_s > 0)) bad(file, "watchdog.timeout_s", "must be > 0");

  const json& rec = section(doc, "records", file);
  read(rec, "retention", c.record_retention, file, "records.");
  read(rec, "retention_bytes", c.record_retention_bytes, file, "records.");
  read(rec, "max_record_bytes", c.record_max_bytes, file, "records.");
  if (c.record_max_bytes < 4096) bad(file, "records.max_record_bytes", "must be at least 4096");

  const json& mq = section(doc, "mqtt", file);
  read(mq, "url", c.mqtt.url, file, "mqtt.");
  read(mq, "robot_id", c.mqtt.robot_id, file, "mqtt.");
  read_path(mq, "ca_file", c.mqtt.ca_file, file, "mqtt.");
  read(mq, "console_url", c.mqtt.console_url, file, "mqtt.");
  read(mq, "telemetry_rate_hz", c.mqtt.telemetry_rate_hz, file, "mqtt.");
  read(mq, "keepalive_s", c.mqtt.keepalive_s, file, "mqtt.");
  read(mq, "queue_messages", c.mqtt.queue_messages, file, "mqtt.");
  if (!c.mqtt.url.empty() && !c.mqtt.url.starts_with("mqtt://") && !c.mqtt.url.starts_with("mqtts://"))
    bad(file, "mqtt.url", "must start with mqtt:// or mqtts://");
  if (!(c.mqtt.telemetry_rate_hz > 0)) bad(file, "mqtt.telemetry_rate_hz", "must be > 0");
  if (c.mqtt.keepalive_s < 5 || c.mqtt.keepalive_s > 3600) bad(file, "mqtt.keepalive_s", "must be 5..3600");
  if (c.mqtt.queue_messages < 16) bad(file, "mqtt.queue_messages", "must be at least 16");

  const json& rt = section(doc, "realtime", file);
  read(rt, "priority", c.rt_priority, file, "realtime.");
  read(rt, "cpu", c.rt_cpu, file, "realtime.");
  read(rt, "require", c.rt_require, file, "realtime.");
  return c;
}

}  // namespace telerobot::server
