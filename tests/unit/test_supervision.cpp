// The systemd notifier against a real notify socket: this process plays systemd by binding
// a unix datagram socket and pointing NOTIFY_SOCKET (and WATCHDOG_USEC/WATCHDOG_PID) at it.
#include <gtest/gtest.h>
#include <poll.h>
#include <spdlog/sinks/ringbuffer_sink.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "supervision.hpp"

namespace telerobot::server {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

// A bound notify socket in a fresh temporary directory.
class NotifySocket {
 public:
  NotifySocket() {
    std::string dir = (std::filesystem::temp_directory_path() / "telerobot-notify-XXXXXX").string();
    if (mkdtemp(dir.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    dir_ = dir;
    path_ = dir_ / "notify.sock";
    fd_ = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, path_.c_str(), sizeof addr.sun_path - 1);
    if (fd_ < 0 || bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
      throw std::runtime_error("cannot bind the notify socket");
    }
  }
  ~NotifySocket() {
    if (fd_ >= 0) close(fd_);
    std::filesystem::remove_all(dir_);
  }
  NotifySocket(const NotifySocket&) = delete;
  NotifySocket& operator=(const NotifySocket&) = delete;

  const std::filesystem::path& path() const { return path_; }

  // The next datagram, or nothing within `timeout`.
  std::optional<std::string> receive(std::chrono::milliseconds timeout) {
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, static_cast<int>(timeout.count())) != 1) return std::nullopt;
    char buffer[4096];
    const ssize_t n = recv(fd_, buffer, sizeof buffer, 0);
    if (n < 0) return std::nullopt;
    return std::string(buffer, static_cast<std::size_t>(n));
  }

  // Every datagram that arrives within `window`.
  std::vector<std::string> collect(Clock::duration window) {
    std::vector<std::string> messages;
    const auto deadline = Clock::now() + window;
    for (auto now = Clock::now(); now < deadline; now = Clock::now()) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - now);
      if (auto m = receive(std::max(left, 1ms))) messages.push_back(*m);
    }
    return messages;
  }

  // Waits up to `timeout` for a datagram containing `needle`, skipping others.
  std::optional<std::string> wait_for(const std::string& needle, Clock::duration timeout) {
    const auto deadline = Clock::now() + timeout;
    while (Clock::now() < deadline) {
      if (auto m = receive(10ms); m && m->find(needle) != std::string::npos) return m;
    }
    return std::nullopt;
  }

 private:
  std::filesystem::path dir_;
  std::filesystem::path path_;
  int fd_ = -1;
};

long count(const std::vector<std::string>& messages, const std::string& message) {
  return std::count(messages.begin(), messages.end(), message);
}

// Sets the variables systemd gives a Type=notify service with WatchdogSec, and clears them.
class SupervisionTest : public ::testing::Test {
 protected:
  void under_systemd(const std::string& watchdog_usec, pid_t watchdog_pid = getpid()) {
    setenv("NOTIFY_SOCKET", socket_.path().c_str(), 1);
    setenv("WATCHDOG_USEC", watchdog_usec.c_str(), 1);
    setenv("WATCHDOG_PID", std::to_string(watchdog_pid).c_str(), 1);
  }
  void TearDown() override {
    unsetenv("NOTIFY_SOCKET");
    unsetenv("WATCHDOG_USEC");
    unsetenv("WATCHDOG_PID");
  }
  NotifySocket socket_;
};

TEST(ProgressCheck, TrueOnlyWhenTheCounterAdvancedSinceThePreviousCheck) {
  uint64_t cycles = 7;
  ProgressCheck advanced([&cycles] { return cycles; });
  EXPECT_FALSE(advanced());  // same as at construction
  cycles += 1000;
  EXPECT_TRUE(advanced());
  EXPECT_FALSE(advanced());
  cycles += 1;
  EXPECT_TRUE(advanced());
}

TEST_F(SupervisionTest, SendsReadyThenWatchdogOnlyWhileAliveThenStopping) {
  under_systemd("200000");  // WatchdogSec=0.2 s: a ping every 100 ms
  std::atomic<bool> alive{true};
  std::atomic<int> dead_checks{0};
  SystemdNotifier notifier([&] {
    if (alive.load()) return true;
    ++dead_checks;
    return false;
  });
  ASSERT_TRUE(notifier.enabled());
  EXPECT_EQ(notifier.ping_interval(), 100ms);

  notifier.ready("listening on https://127.0.0.1:8443");
  EXPECT_EQ(socket_.receive(1s), "READY=1\nSTATUS=listening on https://127.0.0.1:8443");

  notifier.start();
  const auto alive_messages = socket_.collect(550ms);
  EXPECT_GE(count(alive_messages, "WATCHDOG=1"), 3);
  EXPECT_LE(count(alive_messages, "WATCHDOG=1"), 6);

  alive = false;
  // Once the thread has seen the loop dead, every ping it sent before is already queued.
  for (const auto deadline = Clock::now() + 2s; dead_checks.load() == 0 && Clock::now() < deadline;) {
    std::this_thread::sleep_for(5ms);
  }
  ASSERT_GT(dead_checks.load(), 0);
  socket_.collect(20ms);
  const uint64_t pings_when_dead = notifier.pings();
  const auto dead_messages = socket_.collect(500ms);
  EXPECT_EQ(count(dead_messages, "WATCHDOG=1"), 0);
  EXPECT_GE(dead_checks.load(), 3);  // still checking, just not pinging
  EXPECT_EQ(notifier.pings(), pings_when_dead);

  alive = true;
  EXPECT_TRUE(socket_.wait_for("WATCHDOG=1", 1s)) << "pings resume when the loop advances again";

  notifier.stopping("bringing the arm to rest");
  const auto stopping = socket_.wait_for("STOPPING=1", 1s);
  ASSERT_TRUE(stopping);
  EXPECT_EQ(*stopping, "STOPPING=1\nSTATUS=bringing the arm to rest");
  EXPECT_EQ(count(socket_.collect(300ms), "WATCHDOG=1"), 0);  // systemd no longer watches
}

// As telerobotd wires it: pings while the loop's cycle counter moves, none once it stalls.
TEST_F(SupervisionTest, ProgressCheckOfACycleCounterDrivesThePings) {
  under_systemd("100000");  // a ping every 50 ms
  std::atomic<uint64_t> cycles{0};
  std::atomic<bool> running{true};
  std::thread loop([&] {
    while (running) {
      ++cycles;
      std::this_thread::sleep_for(1ms);
    }
  });
  SystemdNotifier notifier(ProgressCheck([&] { return cycles.load(); }));
  notifier.start();
  EXPECT_GE(count(socket_.collect(300ms), "WATCHDOG=1"), 3);
  running = false;
  loop.join();
  socket_.collect(120ms);  // at most one check saw the last cycles
  EXPECT_EQ(count(socket_.collect(300ms), "WATCHDOG=1"), 0);
}

TEST_F(SupervisionTest, StallIsLoggedOnceAndShownInTheStatus) {
  under_systemd("40000");  // a ping every 20 ms
  auto sink = std::make_shared<spdlog::sinks::ringbuffer_sink_mt>(64);
  const auto previous = spdlog::default_logger();
  spdlog::set_default_logger(std::make_shared<spdlog::logger>("test", sink));
  {
    SystemdNotifier notifier([] { return false; });
    notifier.start();
    const auto messages = socket_.collect(300ms);
    EXPECT_EQ(count(messages, "WATCHDOG=1"), 0);
    EXPECT_EQ(count(messages, "STATUS=control loop not advancing: watchdog pings withheld"), 1);
  }
  spdlog::set_default_logger(previous);
  const auto logged = sink->last_raw();
  const long errors = std::count_if(logged.begin(), logged.end(),
                                    [](const auto& m) { return m.level == spdlog::level::err; });
  EXPECT_EQ(errors, 1);
}

TEST_F(SupervisionTest, ThrowingCheckCountsAsNotAlive) {
  under_systemd("40000");
  SystemdNotifier notifier([]() -> bool { throw std::runtime_error("controller gone"); });
  notifier.start();
  EXPECT_EQ(count(socket_.collect(200ms), "WATCHDOG=1"), 0);
  EXPECT_EQ(notifier.pings(), 0u);
}

TEST_F(SupervisionTest, StopReturnsAtOnceDuringALongInterval) {
  under_systemd("20000000");  // a ping every 10 s
  SystemdNotifier notifier([] { return true; });
  notifier.start();
  std::this_thread::sleep_for(20ms);
  const auto begin = Clock::now();
  notifier.stop();
  EXPECT_LT(Clock::now() - begin, 500ms);
  EXPECT_EQ(notifier.pings(), 0u);
}

TEST_F(SupervisionTest, NoWatchdogWhenSystemdWatchesAnotherProcess) {
  under_systemd("40000", getpid() + 1);
  std::atomic<int> checks{0};
  SystemdNotifier notifier([&] { return ++checks > 0; });
  EXPECT_TRUE(notifier.enabled());
  EXPECT_EQ(notifier.ping_interval().count(), 0);
  notifier.start();
  notifier.ready("up");
  EXPECT_EQ(socket_.receive(1s), "READY=1\nSTATUS=up");
  EXPECT_EQ(count(socket_.collect(150ms), "WATCHDOG=1"), 0);
  EXPECT_EQ(checks.load(), 0);
}

TEST_F(SupervisionTest, EverythingIsANoOpOutsideSystemd) {
  setenv("WATCHDOG_USEC", "40000", 1);  // without NOTIFY_SOCKET there is no one to tell
  std::atomic<int> checks{0};
  SystemdNotifier notifier([&] { return ++checks > 0; });
  EXPECT_FALSE(notifier.enabled());
  EXPECT_EQ(notifier.ping_interval().count(), 0);
  notifier.ready("up");
  notifier.start();
  notifier.status("still up");
  std::this_thread::sleep_for(100ms);
  notifier.stopping();
  notifier.stop();
  EXPECT_EQ(checks.load(), 0);
  EXPECT_FALSE(socket_.receive(50ms));
}

}  // namespace
}  // namespace telerobot::server
