#pragma once
// The shared state of the telemetry stream: who is connected, at what rate, and the fan-out
// of controller telemetry and events. Telemetry is serialized once per batch and rate class;
// each client's own session adds its seq and decides what to drop (see websocket_session).
#include <atomic>
#include <boost/asio/any_io_executor.hpp>
#include <boost/asio/strand.hpp>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <vector>

#include "telerobot/control/types.hpp"

namespace telerobot::server {

class Metrics;
class SendBatch;

// What a stream connection offers the hub. Both calls may come from any thread and must
// not block: implementations post to their own strand.
class StreamClient {
 public:
  virtual ~StreamClient() = default;
  // `samples` is a JSON array of telemetry samples; droppable when the client is slow.
  virtual void send_telemetry(std::shared_ptr<const std::string> samples) = 0;
  // A whole message (event, lock change); never dropped.
  virtual void send_message(std::shared_ptr<const std::string> message) = 0;
  // Closes the stream (server shutdown).
  virtual void close() = 0;
};

// A member of the hub that hands what it gets to callbacks: the MQTT publisher's tap on the
// same telemetry and events the streams get. The callbacks run on the hub's threads and
// must not block.
class StreamTap final : public StreamClient {
 public:
  using Sink = std::function<void(std::shared_ptr<const std::string>)>;
  StreamTap(Sink telemetry, Sink message) : telemetry_(std::move(telemetry)), message_(std::move(message)) {}
  void send_telemetry(std::shared_ptr<const std::string> samples) override { telemetry_(std::move(samples)); }
  void send_message(std::shared_ptr<const std::string> message) override { message_(std::move(message)); }
  void close() override {}

 private:
  Sink telemetry_, message_;
};

class StreamHub {
 public:
  StreamHub(boost::asio::any_io_executor executor, double control_rate_hz, double flush_interval_s,
            Metrics& metrics, double min_rate_hz = 1.0);

  // `rate_hz` is clamped to [min_rate_hz, control rate] (anything not a positive finite
  // number gets the minimum). Returns the rate in effect. `session`: the browser session
  // the stream belongs to (empty for a bearer token).
  double join(const std::shared_ptr<StreamClient>& client, double rate_hz, std::string session = {});
  double set_rate(const StreamClient* client, double rate_hz);
  void leave(const StreamClient* client);
  // Closes every stream of a browser session (logout, expiry).
  void close_session(const std::string& session);
  std::size_t size() const;

  // The controller's telemetry sink: copies and posts, never blocks on the network. Samples
  // are gathered on the caller's side and posted to the hub's strand only when a rate class
  // has a message to send (its flush window's last cycle is in) or 256 have gathered, not at
  // every pump round: a post wakes an I/O thread. With no member they are dropped. One
  // caller at a time (the controller's pump).
  void on_samples(std::span<const control::TelemetrySample> samples);
  static constexpr std::size_t kMaxGathered = 256;
  // Sends one message to every client.
  void broadcast(std::string message);
  // Closes every stream (shutdown).
  void close_all();

  double control_rate_hz() const { return control_rate_hz_; }
  // The streams' batched sends: told when a flush is handed out (before the hub starts).
  void set_send_batch(SendBatch* sends) { sends_ = sends; }

 private:
  struct Member {
    std::weak_ptr<StreamClient> client;
    const StreamClient* key;
    unsigned divisor;  // every divisor-th control cycle goes to this client
    std::string session;
  };
  struct RateClass {
    std::string pending;  // comma-joined sample objects
    uint64_t window = 0;  // cycle / flush_cycles of what is pending
    bool has_pending = false;
  };
  unsigned divisor_for(double rate_hz) const;
  void process(const std::vector<control::TelemetrySample>& batch);
  void flush(unsigned divisor, RateClass& rc);

  // The first cycle at which a class's flush window ends (process() sets it; a join or a rate
  // change sets 0 and changed_, so the next samples are posted at once).
  void changed();
  std::atomic<uint64_t> due_cycle_{0};
  std::atomic<bool> changed_{false};
  std::atomic<std::size_t> member_count_{0};
  std::vector<control::TelemetrySample> gathered_;  // on_samples's side only
  SendBatch* sends_ = nullptr;

  boost::asio::strand<boost::asio::any_io_executor> strand_;
  double control_rate_hz_;
  double flush_interval_s_;
  double min_rate_hz_;
  Metrics& metrics_;
  mutable std::mutex mutex_;
  std::vector<Member> members_;
  std::map<unsigned, RateClass> classes_;                     // touched only on strand_
  std::vector<std::shared_ptr<StreamClient>> flush_clients_;  // flush's scratch, on strand_
  std::string text_;  // process()'s scratch, on strand_: the batch's samples as JSON
  std::vector<std::pair<std::size_t, std::size_t>> spans_;  // each sample's [begin, end) in text_
};

}  // namespace telerobot::server
