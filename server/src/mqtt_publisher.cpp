#include "mqtt_publisher.hpp"

#include <mosquitto.h>
#include <spdlog/spdlog.h>

#include <cerrno>
#include <charconv>
#include <nlohmann/json.hpp>

#include "metrics.hpp"
#include "telerobot/error.hpp"

namespace telerobot::server {
namespace {

using nlohmann::json;

constexpr auto kStatePoll = std::chrono::milliseconds(50);
// "At least once a second while moving" (API.md), with room for a late poll.
constexpr auto kMovingStateEvery = std::chrono::milliseconds(500);
constexpr std::size_t kMaxQueuedEvents = 256;
// Between connection attempts: 1, 2, 4, 8, 8 ... s, so within 8 s of the broker's return.
constexpr auto kReconnectMin = std::chrono::seconds(1), kReconnectMax = std::chrono::seconds(8);

[[noreturn]] void bad(const std::string& code, const std::string& message) {
  throw Error(ErrorKind::invalid, code, message);
}

std::once_flag lib_once;

std::string describe(int rc) {
  if (rc == MOSQ_ERR_ERRNO) return std::strerror(errno);
  return mosquitto_strerror(rc);
}

bool moving(const std::string& controller) {
  return controller == "running" || controller == "holding" || controller == "stopping";
}

}  // namespace

MqttUrl parse_mqtt_url(const std::string& url) {
  MqttUrl u;
  std::string_view rest(url);
  if (rest.starts_with("mqtt://")) {
    rest.remove_prefix(7);
  } else if (rest.starts_with("mqtts://")) {
    rest.remove_prefix(8);
    u.tls = true;
    u.port = 8883;
  } else {
    bad("bad_mqtt_url", "MQTT URL '" + printable(url) + "' must start with mqtt:// or mqtts://");
  }
  if (rest.ends_with('/')) rest.remove_suffix(1);
  std::string_view host = rest, port;
  if (rest.starts_with('[')) {
    const auto close = rest.find(']');
    if (close == std::string_view::npos) bad("bad_mqtt_url", "MQTT URL '" + printable(url) + "': unclosed [");
    host = rest.substr(1, close - 1);
    rest.remove_prefix(close + 1);
    if (!rest.empty() && !rest.starts_with(':'))
      bad("bad_mqtt_url", "MQTT URL '" + printable(url) + "': expected :PORT after ]");
    if (!rest.empty()) port = rest.substr(1);
  } else if (const auto colon = rest.rfind(':'); colon != std::string_view::npos) {
    host = rest.substr(0, colon);
    port = rest.substr(colon + 1);
  }
  if (host.empty() || host.find_first_of("/?#@ ") != std::string_view::npos)
    bad("bad_mqtt_url",
        "MQTT URL '" + printable(url) + "' needs a host name and nothing else (no path, no user)");
  if (!port.empty()) {
    int p = 0;
    const auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), p);
    if (ec != std::errc() || end != port.data() + port.size() || p < 1 || p > 65535)
      bad("bad_mqtt_url", "MQTT URL '" + printable(url) + "': the port must be 1..65535");
    u.port = p;
  }
  u.host = std::string(host);
  return u;
}

void check_robot_id(const std::string& id) {
  const bool ok = !id.empty() && id.size() <= 64 &&
                  id.find_first_not_of(
                      "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                      "0123456789_.-") == std::string::npos;
  if (!ok)
    bad("bad_robot_id",
        "robot id '" + printable(id) +
            "' must be 1 to 64 letters, digits, '_', '.' or '-' (it is one MQTT topic level)");
}

MqttPublisher::MqttPublisher(MqttOptions options, Metrics& metrics, StateSource state)
    : options_(std::move(options)),
      url_(parse_mqtt_url(options_.url)),
      prefix_("telerobot/" + options_.robot_id + "/"),
      metrics_(metrics),
      state_(std::move(state)) {
  check_robot_id(options_.robot_id);
  std::call_once(lib_once, [] { mosquitto_lib_init(); });
  // A clean session: nothing of an earlier connection is wanted (retained messages are the
  // broker's business, not the session's). The id lets a restarted telerobotd take over at once.
  mosq_ = mosquitto_new(("telerobotd-" + options_.robot_id).c_str(), true, this);
  if (!mosq_) throw Error(ErrorKind::internal, "mqtt_failed", "libmosquitto: cannot make a client");
  mosquitto_connect_callback_set(mosq_, &MqttPublisher::on_connect_cb);
  mosquitto_disconnect_callback_set(mosq_, &MqttPublisher::on_disconnect_cb);
  mosquitto_publish_callback_set(mosq_, &MqttPublisher::on_publish_cb);
  mosquitto_threaded_set(mosq_, true);  // publish() from the publisher thread, the loop on network_
  const std::string will_topic = prefix_ + "online";
  int rc = mosquitto_will_set(mosq_, will_topic.c_str(), 5, "false", 1, true);
  if (rc == MOSQ_ERR_SUCCESS && !options_.username.empty())
    rc = mosquitto_username_pw_set(mosq_, options_.username.c_str(),
                                   options_.password.empty() ? nullptr : options_.password.c_str());
  if (rc == MOSQ_ERR_SUCCESS && url_.tls) {
    const char* ca = options_.ca_file.empty() ? nullptr : options_.ca_file.c_str();
    rc = mosquitto_tls_set(mosq_, ca, ca ? nullptr : "/etc/ssl/certs", nullptr, nullptr, nullptr);
    // Verify the broker's certificate and name; TLS 1.2 at least.
    if (rc == MOSQ_ERR_SUCCESS) rc = mosquitto_tls_opts_set(mosq_, 1, "tlsv1.2", nullptr);
    if (rc == MOSQ_ERR_SUCCESS) rc = mosquitto_tls_insecure_set(mosq_, false);
  }
  if (rc != MOSQ_ERR_SUCCESS) {
    mosquitto_destroy(mosq_);
    bad("bad_mqtt_config",
        "MQTT: " + describe(rc) + (url_.tls ? " (is mqtt.ca_file a readable PEM file?)" : ""));
  }
  metrics_.mqtt_enabled = true;
}

MqttPublisher::~MqttPublisher() {
  stop();
  mosquitto_destroy(mosq_);
}

void MqttPublisher::set_info(const nlohmann::json& info) {
  info_ = info.dump();
}

void MqttPublisher::start() {
  network_ = std::thread([this] { run_network(); });
  thread_ = std::thread([this] { run(); });
}

// What mosquitto_loop_start would do, except that it never gives up: libmosquitto's own loop
// ends for good on a TLS or protocol error, or when the very first connection attempt fails.
void MqttPublisher::run_network() {
  auto delay = kReconnectMin;
  bool first = true;
  for (;;) {
    {
      std::lock_guard lock(mutex_);
      if (network_stop_) return;
    }
    // Non-blocking connects: a broker that does not answer never holds up stop().
    int rc = first ? mosquitto_connect_async(mosq_, url_.host.c_str(), url_.port, options_.keepalive_s)
                   : mosquitto_reconnect_async(mosq_);
    first = false;
    if (rc == MOSQ_ERR_SUCCESS) {
      while ((rc = mosquitto_loop(mosq_, 1000, 1)) == MOSQ_ERR_SUCCESS) {
        std::lock_guard lock(mutex_);
        if (network_stop_) return;
      }
    }
    if (disconnecting_) return;  // stop(): the goodbye has been said
    if (connected_.exchange(false))
      on_disconnect_cb(mosq_, this, rc == MOSQ_ERR_SUCCESS ? MOSQ_ERR_CONN_LOST : rc);
    if (had_session_.exchange(false)) delay = kReconnectMin;  // it worked in between: start the backoff again
    note_down(describe(rc));
    std::unique_lock lock(mutex_);
    if (wake_network_.wait_for(lock, delay, [&] { return network_stop_; })) return;
    delay = std::min(delay * 2, kReconnectMax);
  }
}

void MqttPublisher::on_telemetry(std::shared_ptr<const std::string> samples) {
  // The seq is taken even when the message is dropped: a gap tells a subscriber that it
  // missed messages, here or at the broker.
  const uint64_t seq = ++telemetry_seq_;
  {
    std::lock_guard lock(mutex_);
    if (stopping_) return;
    if (telemetry_.size() >= options_.queue_messages) {
      ++metrics_.mqtt_dropped_queue_full;
      return;
    }
    telemetry_.push_back(Queued{seq, std::move(samples)});
  }
  wake_.notify_one();
}

void MqttPublisher::on_message(std::shared_ptr<const std::string> message) {
  {
    std::lock_guard lock(mutex_);
    if (stopping_) return;
    if (events_.size() >= kMaxQueuedEvents) {
      ++metrics_.mqtt_dropped_queue_full;
      return;
    }
    events_.push_back(std::move(message));
  }
  wake_.notify_one();
}

void MqttPublisher::run() {
  std::deque<Queued> telemetry;
  std::deque<std::shared_ptr<const std::string>> events;
  auto down_since = Clock::now();
  for (;;) {
    bool announce = false;
    {
      std::unique_lock lock(mutex_);
      wake_.wait_for(lock, kStatePoll,
                     [&] { return stopping_ || announce_ || !telemetry_.empty() || !events_.empty(); });
      if (stopping_) return;
      telemetry.swap(telemetry_);
      events.swap(events_);
      std::swap(announce, announce_);
    }
    if (announce) this->announce();
    for (auto& e : events) {
      // Only events go to `events`; the stream's other messages have no place on MQTT.
      const json j = json::parse(*e, nullptr, false);
      if (!j.is_object() || !j.contains("type") || j["type"] != "event") continue;
      publish(prefix_ + "events", *e, 1, false);
    }
    events.clear();
    for (auto& t : telemetry) {
      std::string payload;
      payload.reserve(t.body->size() + 48);
      payload += R"({"type":"telemetry","seq":)";
      payload += std::to_string(t.seq);
      payload += R"(,"samples":)";
      payload += *t.body;
      payload += '}';
      publish(prefix_ + "telemetry", payload, 0, false);
    }
    telemetry.clear();
    publish_state(false);  // on a change, and while moving
    // A connection attempt that neither succeeds nor fails (a broker that does not answer).
    const auto now = Clock::now();
    if (connected_) down_since = now;
    if (now - down_since > std::chrono::seconds(3)) note_down("no answer");
  }
}

void MqttPublisher::announce() {
  publish(prefix_ + "online", "true", 1, true);
  if (!info_.empty()) publish(prefix_ + "info", info_, 1, true);
  publish_state(true);
}

void MqttPublisher::publish_state(bool force) {
  json s;
  try {
    s = state_();
  } catch (const std::exception& e) {
    spdlog::debug("MQTT: no state: {}", e.what());
    return;
  }
  const std::string controller = s.value("controller", "");
  std::string key = controller + '|' + s.value("motion_id", json()).dump() + '|';
  if (auto lock = s.find("lock"); lock != s.end() && lock->is_object())
    key += lock->value("holder", json()).dump();
  const auto now = Clock::now();
  const bool due = moving(controller) && now - last_state_at_ >= kMovingStateEvery;
  if (!force && !due && key == last_state_key_) return;
  if (publish(prefix_ + "state", s.dump(), 1, true)) {
    last_state_key_ = std::move(key);
    last_state_at_ = now;
  }
}

bool MqttPublisher::publish(const std::string& topic, const std::string& payload, int qos, bool retain) {
  if (!connected_) {
    ++metrics_.mqtt_dropped_offline;
    return false;
  }
  if (in_flight_.fetch_add(1) >= static_cast<int64_t>(options_.max_in_flight)) {
    --in_flight_;
    ++metrics_.mqtt_dropped_broker_slow;
    return false;
  }
  const int rc = mosquitto_publish(mosq_, nullptr, topic.c_str(), static_cast<int>(payload.size()),
                                   payload.data(), qos, retain);
  if (rc != MOSQ_ERR_SUCCESS) {
    --in_flight_;
    ++metrics_.mqtt_dropped_offline;
    return false;
  }
  ++metrics_.mqtt_messages_published;
  return true;
}

void MqttPublisher::note_down(const std::string& why) {
  if (down_logged_.exchange(true)) return;
  spdlog::warn("MQTT: broker {} not reachable ({}); serving as usual, retrying every 8 s at most",
               options_.url, why);
}

void MqttPublisher::on_connect_cb(mosquitto*, void* self, int rc) {
  auto* p = static_cast<MqttPublisher*>(self);
  if (rc != 0) {
    // Refused (credentials, not authorized): tried again after the backoff.
    p->note_down(std::string("refused: ") + mosquitto_connack_string(rc));
    return;
  }
  p->in_flight_ = 0;
  p->connected_ = true;
  p->had_session_ = true;
  p->metrics_.mqtt_connected = 1;
  ++p->metrics_.mqtt_connections;
  p->down_logged_ = false;
  spdlog::info("MQTT: connected to {} as {}", p->options_.url, p->prefix_ + "#");
  {
    std::lock_guard lock(p->mutex_);
    p->announce_ = true;
  }
  p->wake_.notify_one();
}

void MqttPublisher::on_disconnect_cb(mosquitto*, void* self, int rc) {
  auto* p = static_cast<MqttPublisher*>(self);
  const bool was = p->connected_.exchange(false);
  p->metrics_.mqtt_connected = 0;
  p->in_flight_ = 0;    // what libmosquitto had not written is gone with the connection
  if (rc == 0) return;  // our own disconnect
  if (was) {
    p->down_logged_ = true;
    spdlog::warn("MQTT: lost the broker {} ({}); reconnecting with backoff (at most 8 s)", p->options_.url,
                 describe(rc));
  }
}

void MqttPublisher::on_publish_cb(mosquitto*, void* self, int) {
  auto* p = static_cast<MqttPublisher*>(self);
  if (p->in_flight_.fetch_sub(1) <= 0) ++p->in_flight_;  // a resend after a reconnect
}

void MqttPublisher::stop() {
  {
    std::lock_guard lock(mutex_);
    if (stopping_) return;
    stopping_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
  if (!network_.joinable()) return;
  if (connected_) {
    // A clean goodbye: the broker does not send the will on a clean disconnect, so the
    // retained `online` is set to false here.
    publish_state(true);
    publish(prefix_ + "online", "false", 1, true);
    for (int i = 0; i < 100 && in_flight_ > 0 && connected_; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    disconnecting_ = true;
    mosquitto_disconnect(mosq_);
    for (int i = 0; i < 50 && connected_; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  disconnecting_ = true;
  {
    std::lock_guard lock(mutex_);
    network_stop_ = true;
  }
  wake_network_.notify_all();
  mosquitto_disconnect(mosq_);  // wakes a loop waiting in select()
  network_.join();
}

}  // namespace telerobot::server
