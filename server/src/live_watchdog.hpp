#pragma once
// The live-increment watchdog: while increments execute, the operator must keep talking
// (an increment or a heartbeat at least every timeout_s); when it falls silent or its
// stream closes, the arm is halted with halt_live() and a `watchdog` event goes out.
#include <boost/asio/any_io_executor.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <chrono>
#include <cstdint>
#include <functional>
#include <mutex>
#include <set>
#include <string>

#include "telerobot/control/controller_api.hpp"

namespace telerobot::server {

class StreamHub;
class Metrics;

class LiveWatchdog {
 public:
  using Clock = std::chrono::steady_clock;
  LiveWatchdog(boost::asio::any_io_executor executor, control::ControllerApi& controller, StreamHub& hub,
               Metrics& metrics, double timeout_s);

  // Also runs `housekeeping` every tick (lock expiry).
  void start(std::function<void()> housekeeping);
  void stop();

  // An increment or heartbeat from an operator; `stream_id` 0 for REST.
  void note_activity(uint64_t stream_id);
  void stream_closed(uint64_t stream_id);
  // Whether the controller emits `watchdog` itself on halt_live (then we do not).
  void set_controller_emits_event(bool v) { controller_emits_event_ = v; }

 private:
  bool executing() const;
  void trip(const std::string& reason);
  void arm_timer();

  boost::asio::strand<boost::asio::any_io_executor> strand_;
  boost::asio::steady_timer timer_;
  control::ControllerApi& controller_;
  StreamHub& hub_;
  Metrics& metrics_;
  Clock::duration timeout_;
  std::function<void()> housekeeping_;
  bool controller_emits_event_ = false;
  bool stopped_ = false;

  std::mutex mutex_;
  Clock::time_point last_activity_{};
  bool tripped_ = false;             // until the next activity
  std::set<uint64_t> live_streams_;  // streams that sent increments or heartbeats
};

}  // namespace telerobot::server
