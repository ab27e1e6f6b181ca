#pragma once
// Process supervision by systemd (deploy/systemd/telerobotd.service, Type=notify): READY=1
// once the server listens, STOPPING=1 on shutdown, and WATCHDOG=1 every WatchdogSec/2 but
// only while the caller's `alive` predicate holds. A process whose control loop wedged thus
// stops pinging and systemd kills and restarts it, whereas a thread that merely pinged on a
// timer would keep a dead loop "healthy". Outside systemd (no NOTIFY_SOCKET) every call is
// a cheap no-op and no thread starts. Not real-time code; no Beast or Asio here.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>

namespace telerobot::server {

// An `alive` building block: true when `counter` moved since the previous call (the first
// call compares with the value at construction). Stateful: give each caller its own copy.
class ProgressCheck {
 public:
  explicit ProgressCheck(std::function<uint64_t()> counter);
  bool operator()();

 private:
  std::function<uint64_t()> counter_;
  uint64_t last_ = 0;
};

class SystemdNotifier {
 public:
  // Reads NOTIFY_SOCKET, WATCHDOG_USEC and WATCHDOG_PID once, here. `alive` runs on the
  // notifier's thread once per ping interval; it must not block, and an exception from it
  // counts as "not alive".
  explicit SystemdNotifier(std::function<bool()> alive);
  ~SystemdNotifier();  // calls stop()
  SystemdNotifier(const SystemdNotifier&) = delete;
  SystemdNotifier& operator=(const SystemdNotifier&) = delete;

  // Whether systemd listens (NOTIFY_SOCKET is set).
  bool enabled() const noexcept { return enabled_; }
  // WATCHDOG=1 period, WATCHDOG_USEC/2; zero when systemd asked for no watchdog.
  std::chrono::microseconds ping_interval() const noexcept { return interval_; }
  // WATCHDOG=1 messages sent so far.
  uint64_t pings() const noexcept { return pings_.load(std::memory_order_relaxed); }

  // READY=1 with STATUS=`status`: the service is up (systemctl start returns now).
  void ready(std::string_view status);
  // STATUS=`status`, shown by systemctl status.
  void status(std::string_view status);
  // Starts the watchdog thread (only when systemd asked for a watchdog). Idempotent.
  void start();
  // Stops the watchdog thread, then sends STOPPING=1 with STATUS=`status`. systemd enforces
  // no watchdog while a service stops (TimeoutStopSec= does), and the loop halting during
  // shutdown must not read as a stall.
  void stopping(std::string_view status = "shutting down");
  // Stops and joins the watchdog thread at once, whatever the interval. Idempotent.
  void stop();

 private:
  void run();
  bool check_alive(bool log_errors) noexcept;  // logs an exception only when `log_errors`
  void send(const std::string& message) noexcept;

  std::function<bool()> alive_;
  bool enabled_ = false;
  std::chrono::microseconds interval_{0};
  std::atomic<uint64_t> pings_{0};
  std::atomic<bool> send_failed_{false};  // log a failing socket once

  std::mutex mutex_;
  std::condition_variable wake_;
  bool stop_requested_ = false;
  std::string status_;  // restored when the loop advances again after a stall
  std::thread thread_;
};

}  // namespace telerobot::server
