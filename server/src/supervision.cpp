#include "supervision.hpp"

#include <spdlog/spdlog.h>
#include <systemd/sd-daemon.h>

#include <cstdlib>
#include <exception>
#include <utility>

namespace telerobot::server {

ProgressCheck::ProgressCheck(std::function<uint64_t()> counter)
    : counter_(std::move(counter)), last_(counter_()) {}

bool ProgressCheck::operator()() {
  const uint64_t now = counter_();
  const bool moved = now != last_;
  last_ = now;
  return moved;
}

SystemdNotifier::SystemdNotifier(std::function<bool()> alive) : alive_(std::move(alive)) {
  enabled_ = std::getenv("NOTIFY_SOCKET") != nullptr;
  if (!enabled_) return;
  // Also checks WATCHDOG_PID, so a child that inherited the variables does not ping.
  uint64_t usec = 0;
  const int r = sd_watchdog_enabled(0, &usec);
  if (r > 0) {
    interval_ = std::chrono::microseconds(usec / 2);
  } else if (r < 0) {
    spdlog::warn("systemd watchdog: cannot parse WATCHDOG_USEC/WATCHDOG_PID (error {}); no watchdog", -r);
  }
}

SystemdNotifier::~SystemdNotifier() {
  stop();
}

void SystemdNotifier::ready(std::string_view status) {
  if (!enabled_) return;
  {
    std::lock_guard lock(mutex_);
    status_ = status;
  }
  send("READY=1\nSTATUS=" + std::string(status));
}

void SystemdNotifier::status(std::string_view status) {
  if (!enabled_) return;
  {
    std::lock_guard lock(mutex_);
    status_ = status;
  }
  send("STATUS=" + std::string(status));
}

void SystemdNotifier::start() {
  if (!enabled_ || interval_.count() <= 0) return;
  std::lock_guard lock(mutex_);
  if (thread_.joinable() || stop_requested_) return;
  spdlog::info("systemd watchdog: WATCHDOG=1 every {} ms while the control loop advances",
               static_cast<double>(interval_.count()) / 1000.0);
  thread_ = std::thread([this] { run(); });
}

void SystemdNotifier::stopping(std::string_view status) {
  if (!enabled_) return;
  stop();
  send("STOPPING=1\nSTATUS=" + std::string(status));
}

void SystemdNotifier::stop() {
  {
    std::lock_guard lock(mutex_);
    stop_requested_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void SystemdNotifier::run() {
  bool was_alive = true;
  std::unique_lock lock(mutex_);
  // The first check comes one interval after start(), so a progress check has had a whole
  // interval to see the loop advance.
  while (!wake_.wait_for(lock, interval_, [this] { return stop_requested_; })) {
    const std::string last_status = status_;
    lock.unlock();
    const bool alive = check_alive(was_alive);
    if (alive) {
      send("WATCHDOG=1");
      pings_.fetch_add(1, std::memory_order_relaxed);
    }
    if (alive != was_alive) {
      if (!alive) {
        spdlog::error(
            "systemd watchdog: the control loop is not advancing; WATCHDOG=1 withheld, systemd restarts "
            "the service after WatchdogSec");
        send("STATUS=control loop not advancing: watchdog pings withheld");
      } else {
        spdlog::warn("systemd watchdog: the control loop advances again; WATCHDOG=1 resumed");
        send("STATUS=" + last_status);
      }
      was_alive = alive;
    }
    lock.lock();
  }
}

bool SystemdNotifier::check_alive(bool log_errors) noexcept {
  try {
    return alive_ && alive_();
  } catch (const std::exception& e) {
    if (log_errors) spdlog::error("systemd watchdog: the liveness check threw: {}", e.what());
  } catch (...) {
    if (log_errors) spdlog::error("systemd watchdog: the liveness check threw");
  }
  return false;
}

void SystemdNotifier::send(const std::string& message) noexcept {
  // sd_notify opens, sends and closes a datagram socket per call: thread safe, no state.
  const int r = sd_notify(0, message.c_str());
  if (r < 0 && !send_failed_.exchange(true)) {
    spdlog::warn("systemd notify: cannot send to NOTIFY_SOCKET (error {}); further failures not logged", -r);
  }
}

}  // namespace telerobot::server
