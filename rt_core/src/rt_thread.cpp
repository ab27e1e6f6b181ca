#include "telerobot/rt/rt_thread.hpp"

#include <fcntl.h>
#include <linux/futex.h>
#include <malloc.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>

namespace telerobot::rt {
namespace {

constexpr int64_t kNsPerS = 1'000'000'000;

int64_t to_ns(const timespec& ts) noexcept {
  return ts.tv_sec * kNsPerS + ts.tv_nsec;
}
timespec to_timespec(int64_t ns) noexcept {
  timespec ts{};
  ts.tv_sec = ns / kNsPerS;
  ts.tv_nsec = ns % kNsPerS;
  return ts;
}
int64_t now_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);  // vDSO: no system call
  return to_ns(ts);
}

// Touch the stack the loop will use so that no page fault happens after start.
void prefault_stack() noexcept {
  constexpr std::size_t kBytes = 256 * 1024;
  unsigned char buffer[kBytes];
  std::memset(buffer, 0, kBytes);
  asm volatile("" : : "r"(buffer) : "memory");  // keep the writes
}

thread_local bool t_in_loop = false;

// The estop line is a futex word: the periodic thread sleeps on it to its next period.
static_assert(sizeof(std::atomic<uint32_t>) == sizeof(uint32_t) &&
              std::atomic<uint32_t>::is_always_lock_free);
uint32_t* futex_word(const std::atomic<uint32_t>& line) noexcept {
  return reinterpret_cast<uint32_t*>(const_cast<std::atomic<uint32_t>*>(&line));
}

}  // namespace

void raise_estop(LoopFifos& fifos, int64_t arrival_ns) noexcept {
  fifos.estop_arrival_ns.store(arrival_ns, std::memory_order_relaxed);
  fifos.estop_requests.fetch_add(1, std::memory_order_release);
  syscall(SYS_futex, futex_word(fifos.estop_requests), FUTEX_WAKE_PRIVATE, 1, nullptr, nullptr, 0);
}

bool in_loop_thread() noexcept {
  return t_in_loop;
}
void mark_loop_thread(bool in_loop) noexcept {
  t_in_loop = in_loop;
}

std::string lock_process_memory(std::size_t keep_freed_bytes) {
  if (keep_freed_bytes > 0) {
    const auto clamp = [](std::size_t v) {
      return static_cast<int>(std::min<std::size_t>(v, std::numeric_limits<int>::max()));
    };
    mallopt(M_TRIM_THRESHOLD, clamp(keep_freed_bytes));
    mallopt(M_MMAP_THRESHOLD, clamp(std::min<std::size_t>(keep_freed_bytes / 2, std::size_t{32} << 20)));
  }
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) return std::string("mlockall failed: ") + std::strerror(errno);
  return {};
}

std::string set_default_thread_stack(std::size_t bytes) {
  pthread_attr_t attr;
  if (const int e = pthread_getattr_default_np(&attr); e != 0)
    return std::string("pthread_getattr_default_np: ") + std::strerror(e);
  int e = pthread_attr_setstacksize(&attr, bytes);
  if (e == 0) e = pthread_setattr_default_np(&attr);
  pthread_attr_destroy(&attr);
  if (e != 0) return "a default thread stack of " + std::to_string(bytes) + " bytes: " + std::strerror(e);
  return {};
}

RtThread::RtThread(ControlLoop& loop, double period_s, RtThreadOptions options)
    : loop_(loop), period_ns_(static_cast<int64_t>(std::llround(period_s * 1e9))), options_(options) {}

RtThread::~RtThread() {
  stop();
}

void RtThread::start() {
  if (started_) return;
  std::string why;
  if (options_.lock_memory) why = lock_process_memory(options_.keep_freed_bytes);
  if (options_.cpu_dma_latency_us >= 0 && pm_qos_fd_ < 0) {
    pm_qos_fd_ = ::open("/dev/cpu_dma_latency", O_WRONLY | O_CLOEXEC);
    const int32_t value = options_.cpu_dma_latency_us;
    if (pm_qos_fd_ >= 0 && ::write(pm_qos_fd_, &value, sizeof value) != static_cast<ssize_t>(sizeof value)) {
      ::close(pm_qos_fd_);
      pm_qos_fd_ = -1;
    }
  }
  pthread_attr_t attr;
  pthread_attr_init(&attr);
  pthread_attr_setstacksize(&attr, 1024 * 1024);
  bool fifo = options_.priority > 0;
  if (fifo) {
    sched_param param{};
    param.sched_priority = options_.priority;
    pthread_attr_setinheritsched(&attr, PTHREAD_EXPLICIT_SCHED);
    pthread_attr_setschedpolicy(&attr, SCHED_FIFO);
    pthread_attr_setschedparam(&attr, &param);
  }
  if (options_.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(options_.cpu, &set);
    pthread_attr_setaffinity_np(&attr, sizeof(set), &set);
  }
  running_ = true;
  stop_requested_ = false;
  int rc = pthread_create(&thread_, &attr, &RtThread::entry, this);
  if (rc == EPERM && fifo) {
    // Not allowed to use SCHED_FIFO here: fall back to a normal thread, loudly.
    if (options_.require_realtime) {
      pthread_attr_destroy(&attr);
      running_ = false;
      throw std::runtime_error("SCHED_FIFO not permitted (run as root or grant CAP_SYS_NICE / rtprio)");
    }
    why += std::string(why.empty() ? "" : "; ") + "SCHED_FIFO not permitted";
    pthread_attr_setinheritsched(&attr, PTHREAD_INHERIT_SCHED);
    fifo = false;
    rc = pthread_create(&thread_, &attr, &RtThread::entry, this);
  }
  pthread_attr_destroy(&attr);
  if (rc != 0) {
    running_ = false;
    throw std::runtime_error(std::string("cannot start the control thread: ") + std::strerror(rc));
  }
  if (!fifo && options_.priority == 0)
    why += std::string(why.empty() ? "" : "; ") + "normal thread by request";
  if (options_.require_realtime && !why.empty()) {
    // Required and not had: the loop does not run on a thread that cannot keep its period.
    stop_requested_ = true;
    pthread_join(thread_, nullptr);
    running_ = false;
    throw std::runtime_error("real-time scheduling is required (realtime.require) and not available: " + why);
  }
  realtime_ = fifo && why.empty();
  warning_ = why;
  started_ = true;
}

void RtThread::stop() {
  if (!started_) return;
  stop_requested_ = true;
  pthread_join(thread_, nullptr);
  started_ = false;
  running_ = false;
  if (pm_qos_fd_ >= 0) {
    ::close(pm_qos_fd_);
    pm_qos_fd_ = -1;
  }
}

void* RtThread::entry(void* self) noexcept {
  prefault_stack();
  // The loop sleeps in a futex wait, whose timer takes the thread's timer slack. Older
  // kernels, Debian 12's 6.1 among them, leave a SCHED_FIFO thread the 50 µs default and apply
  // it there (clock_nanosleep ignores it for real-time threads); newer ones, 6.18 here, give
  // such a thread none whatever is asked. 1 ns is the least there is (0 means the default).
  prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
  static_cast<RtThread*>(self)->run();
  return nullptr;
}

void RtThread::sleep_until(int64_t deadline_ns) noexcept {
  const timespec deadline = to_timespec(deadline_ns);
  for (;;) {
    // An estop raised since the loop last looked is acted on now, while the period lasts;
    // once it is over, the cycle about to run acts on it first.
    const uint32_t seen = loop_.estops_seen();
    if (loop_.estop_line().load(std::memory_order_acquire) != seen) {
      const int64_t now = now_ns();
      if (now >= deadline_ns) return;
      const double since_period_s = static_cast<double>(now - (deadline_ns - period_ns_)) / kNsPerS;
      if (const int64_t arrival = loop_.estop_between_cycles(since_period_s); arrival > 0) {
        stats_.estop_to_cycle.add(now_ns() - arrival);
      }
      stats_.estops_between_cycles.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    // Sleeps to the absolute deadline (CLOCK_MONOTONIC) unless the line moves from `seen`:
    // woken by raise_estop(), or at once when it moved before the call.
    const long rc = syscall(SYS_futex, futex_word(loop_.estop_line()), FUTEX_WAIT_BITSET_PRIVATE, seen,
                            &deadline, nullptr, FUTEX_BITSET_MATCH_ANY);
    if (rc != 0 && errno == ETIMEDOUT) return;
    // Woken, the line moved, a signal, or spuriously: look again (the deadline holds).
  }
}

void RtThread::run() noexcept {
  int64_t next = now_ns() + period_ns_;
  int32_t previous_compute = 0;
  mark_loop_thread(true);
  while (!stop_requested_.load(std::memory_order_relaxed)) {
    sleep_until(next);
    const int64_t woke = now_ns();
    const int64_t latency = woke - next;
    CycleTiming timing;
    timing.wake_latency_ns = static_cast<int32_t>(std::min<int64_t>(latency, INT32_MAX));
    timing.previous_compute_ns = previous_compute;
    if (latency >= period_ns_) {
      // Overrun: skip the missed periods instead of running them back to back.
      const int64_t missed = latency / period_ns_;
      timing.skipped_periods = static_cast<uint32_t>(missed);
      next += missed * period_ns_;
      stats_.deadline_misses.fetch_add(1, std::memory_order_relaxed);
      stats_.skipped_periods.fetch_add(static_cast<uint64_t>(missed), std::memory_order_relaxed);
    }
    loop_.cycle(timing);
    const int64_t done = now_ns();
    previous_compute = static_cast<int32_t>(done - woke);
    stats_.wake_latency.add(latency);
    stats_.compute.add(done - woke);
    if (const ControlLoop::Acted a = loop_.acted(); a.arrival_ns > 0)
      (a.estop ? stats_.estop_to_cycle : stats_.increment_to_cycle).add(done - a.arrival_ns);
    stats_.cycles.fetch_add(1, std::memory_order_relaxed);
    next += period_ns_;
  }
  running_ = false;
}

}  // namespace telerobot::rt
