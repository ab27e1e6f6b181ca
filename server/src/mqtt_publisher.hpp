#pragma once
// Publishes telemetry, events, retained state and a retained `online` flag to an MQTT broker
// (API.md "MQTT"), so that a fleet scales on a broker instead of on the robot's own server.
//
// Fed by a tap on the stream hub, which must never wait: on_telemetry() and on_event() only
// push a shared pointer onto a bounded queue (a short mutex, no I/O, no allocation beyond the
// queue node). When the queue is full, when more messages are handed to libmosquitto than it
// has written, or while the broker is away, messages are dropped and counted (/metrics).
// Publishing runs on the publisher's own thread and the network (libmosquitto's loop) on
// another, so neither the stream hub nor the control loop ever waits on the broker.
//
// Nothing is ever subscribed: no command arrives over MQTT, and no byte from the broker is
// parsed by telerobotd (libmosquitto reads only the protocol's acknowledgements).
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <thread>

struct mosquitto;

namespace telerobot::server {

class Metrics;

struct MqttUrl {
  bool tls = false;
  std::string host;
  int port = 1883;
};
// `mqtt://HOST[:PORT][/]` or `mqtts://HOST[:PORT][/]` (IPv6 in brackets); default ports 1883
// and 8883. Throws telerobot::Error(invalid) for anything else.
MqttUrl parse_mqtt_url(const std::string& url);
// A robot id is one topic level: 1 to 64 of [A-Za-z0-9_.-]. Throws telerobot::Error(invalid).
void check_robot_id(const std::string& id);

struct MqttOptions {
  std::string url;
  std::string robot_id;
  std::string ca_file;   // mqtts: the broker's CA (PEM); empty: the system's CAs
  std::string username;  // empty: none
  std::string password;
  int keepalive_s = 10;
  std::size_t queue_messages = 1024;  // telemetry waiting for the publisher thread
  std::size_t max_in_flight = 256;    // handed to libmosquitto and not yet written (acked for QoS 1)
};

class MqttPublisher {
 public:
  // The GET /api/v1/state object; called on the publisher's thread, about 20 times a second.
  using StateSource = std::function<nlohmann::json()>;

  // Throws telerobot::Error(invalid) for a bad URL or robot id, or when libmosquitto refuses
  // the options (a CA file it cannot read).
  MqttPublisher(MqttOptions options, Metrics& metrics, StateSource state);
  ~MqttPublisher();
  MqttPublisher(const MqttPublisher&) = delete;
  MqttPublisher& operator=(const MqttPublisher&) = delete;

  // The retained telerobot/<id>/info object; before start().
  void set_info(const nlohmann::json& info);
  // Starts the network and publisher threads; returns at once, broker or not.
  void start();
  // The hub's tap; any thread, never blocks. `samples`: a JSON array of telemetry samples.
  void on_telemetry(std::shared_ptr<const std::string> samples);
  // A stream message (an event); anything that is not an event is ignored.
  void on_message(std::shared_ptr<const std::string> message);
  // Publishes the last state and `online: false`, disconnects, ends the threads. Waits about
  // a second at most for the broker's acknowledgements.
  void stop();

  const std::string& topic_prefix() const { return prefix_; }

 private:
  struct Queued {
    uint64_t seq;  // telemetry only
    std::shared_ptr<const std::string> body;
  };
  using Clock = std::chrono::steady_clock;

  static void on_connect_cb(mosquitto*, void* self, int rc);
  static void on_disconnect_cb(mosquitto*, void* self, int rc);
  static void on_publish_cb(mosquitto*, void* self, int mid);

  void run();          // the publisher thread
  void run_network();  // the network thread: libmosquitto's loop, connecting and reconnecting
  void announce();
  void publish_state(bool force);
  // false when dropped (not connected, or too much in flight); counts either way.
  bool publish(const std::string& topic, const std::string& payload, int qos, bool retain);
  void note_down(const std::string& why);

  MqttOptions options_;
  MqttUrl url_;
  std::string prefix_;  // "telerobot/<robot_id>/"
  Metrics& metrics_;
  StateSource state_;
  std::string info_;  // retained on telerobot/<id>/info at every connection
  mosquitto* mosq_ = nullptr;

  std::mutex mutex_;  // the queues and the flags below
  std::condition_variable wake_;
  std::deque<Queued> telemetry_;
  std::deque<std::shared_ptr<const std::string>> events_;
  bool stopping_ = false;
  bool announce_ = false;  // (re)connected: online, info and state go out again
  bool network_stop_ = false;
  std::condition_variable wake_network_;

  std::atomic<uint64_t> telemetry_seq_{0};
  std::atomic<bool> connected_{false};
  std::atomic<int64_t> in_flight_{0};
  std::atomic<bool> down_logged_{false};
  std::atomic<bool> had_session_{false};  // connected since the last attempt
  std::atomic<bool> disconnecting_{false};

  // Publisher thread only.
  std::string last_state_key_;
  Clock::time_point last_state_at_{};
  std::thread thread_, network_;
};

}  // namespace telerobot::server
