#pragma once
// The wall-clock driver of the control loop: a periodic pthread that sleeps to absolute
// deadlines (next += period). A late wake-up counts as a deadline miss and the periods it
// overran are skipped, never caught up in a burst. SCHED_FIFO and mlockall where the
// system allows; otherwise a warning and a normal thread (unless `require_realtime`).
#include <pthread.h>

#include <atomic>
#include <cstddef>
#include <string>

#include "telerobot/rt/control_loop.hpp"
#include "telerobot/rt/loop_stats.hpp"

namespace telerobot::rt {

// True on the periodic thread once its loop runs (and in lockstep tests that set it): lets
// tests and debug checks tell the real-time context apart. @note real-time safe.
bool in_loop_thread() noexcept;
void mark_loop_thread(bool in_loop) noexcept;

// What the process's memory needs for the loop, called by RtThread::start() with lock_memory:
// mlockall(MCL_CURRENT | MCL_FUTURE), and malloc told to keep up to `keep_freed_bytes` of freed
// memory instead of handing it back to the kernel (M_TRIM_THRESHOLD; M_MMAP_THRESHOLD half of
// it, so buffers up to that size come from the heap). With memory locked, every page handed
// back is faulted in again, zeroed and locked, when the next plan needs it: that was about a
// third of planning the paper's path (telerobot-bench-plan --memory lock-only against daemon).
// Empty when it took effect; otherwise why not (malloc's settings apply either way). 0 leaves
// malloc as it is.
std::string lock_process_memory(std::size_t keep_freed_bytes);

// The stack size of threads created from here on that do not set their own (std::thread's
// included): glibc's default is RLIMIT_STACK, 8 MiB, and under mlockall(MCL_FUTURE) or
// MCL_CURRENT every such stack is faulted in and locked whole. Call it first thing in main(),
// before any thread. Empty when it took effect; otherwise why not.
std::string set_default_thread_stack(std::size_t bytes);
// telerobotd's: every integration suite passed with 128 KiB (stop 26), so 1 MiB leaves 8x for
// paths the tests do not reach and for the sanitizers' larger frames.
inline constexpr std::size_t kDefaultThreadStack = std::size_t{1} << 20;

struct RtThreadOptions {
  int priority = 80;  // SCHED_FIFO priority, 0 for a normal thread
  int cpu = -1;       // pin to this CPU, -1 for none
  bool lock_memory = true;
  bool require_realtime = false;  // throw instead of falling back to a normal thread
  // Ask the kernel (PM QoS, /dev/cpu_dma_latency) to keep the CPUs out of deep idle states
  // while the loop runs: waking from them costs tens of microseconds. -1 leaves it alone.
  int cpu_dma_latency_us = 0;
  std::size_t keep_freed_bytes = std::size_t{64} << 20;  // with lock_memory: see lock_process_memory()
};

class RtThread {
 public:
  RtThread(ControlLoop& loop, double period_s, RtThreadOptions options);
  ~RtThread();
  RtThread(const RtThread&) = delete;
  RtThread& operator=(const RtThread&) = delete;

  // Starts the thread. Throws std::runtime_error with the reason when it cannot start.
  void start();
  // Asks the loop to end after its current cycle and joins it. Idempotent.
  void stop();

  bool running() const noexcept { return running_.load(); }
  bool realtime() const noexcept { return realtime_; }
  // Empty when SCHED_FIFO and mlockall took effect; otherwise why not.
  const std::string& warning() const noexcept { return warning_; }
  const LoopStats& stats() const noexcept { return stats_; }
  LoopStats& stats() noexcept { return stats_; }

 private:
  static void* entry(void* self) noexcept;
  void run() noexcept;
  // To the absolute deadline (CLOCK_MONOTONIC ns), acting on estops raised meanwhile.
  void sleep_until(int64_t deadline_ns) noexcept;

  ControlLoop& loop_;
  int64_t period_ns_;
  RtThreadOptions options_;
  pthread_t thread_{};
  std::atomic<bool> running_{false};
  std::atomic<bool> stop_requested_{false};
  bool started_ = false;
  int pm_qos_fd_ = -1;  // held open for as long as the request should last
  bool realtime_ = false;
  std::string warning_;
  LoopStats stats_;
};

}  // namespace telerobot::rt
