// The engine's lock inherits priority: a SCHED_FIFO waiter (the feeder) is not held up by a
// busy thread of middle priority while a low-priority holder (an I/O thread) is preempted.
// The classic inversion on one CPU: low takes the lock, high waits for it, middle spins. With
// std::mutex, high waits until middle stops; with PiMutex, low runs at high's priority,
// releases, and high gets the lock at once. Needs SCHED_FIFO (root); skipped otherwise.
#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>

#include "telerobot/control/pi_mutex.hpp"

using namespace std::chrono;

namespace {

bool set_fifo(int priority) {
  sched_param sp{};
  sp.sched_priority = priority;
  return pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;
}

void busy_for(steady_clock::duration d) {
  const auto end = steady_clock::now() + d;
  while (steady_clock::now() < end) {
  }
}

void pin_to(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  pthread_setaffinity_np(pthread_self(), sizeof set, &set);
}

// How long the high-priority thread waited for the lock that low holds for `hold` of work,
// with a middle thread spinning for `spin` on the same CPU from shortly after high blocked.
template <typename Mutex>
steady_clock::duration high_waits(steady_clock::duration hold, steady_clock::duration spin, bool& realtime) {
  Mutex m;
  std::atomic<int> stage{0};
  std::atomic<bool> fifo_ok{true};
  steady_clock::duration waited{};
  std::thread low([&] {
    if (!set_fifo(10)) fifo_ok = false;  // first: as a normal thread it would not get onto CPU 0
    pin_to(0);
    std::lock_guard lock(m);
    stage = 1;
    busy_for(hold);  // wall time: preempted, it ends as soon as it runs again after `hold`
  });
  while (stage < 1) std::this_thread::sleep_for(microseconds(50));
  std::thread high([&] {
    if (!set_fifo(30)) fifo_ok = false;  // first: as a normal thread it would not get onto CPU 0
    pin_to(0);
    stage = 2;
    const auto began = steady_clock::now();
    std::lock_guard lock(m);
    waited = steady_clock::now() - began;
  });
  while (stage < 2) std::this_thread::sleep_for(microseconds(50));
  std::this_thread::sleep_for(milliseconds(2));  // high is blocked on the lock by now
  std::thread middle([&] {
    if (!set_fifo(20)) fifo_ok = false;  // first: as a normal thread it would not get onto CPU 0
    pin_to(0);
    busy_for(spin);  // takes CPU 0 from low, unless low runs at high's priority
  });
  middle.join();
  high.join();
  low.join();
  realtime = fifo_ok;
  return waited;
}

}  // namespace

TEST(PiMutex, AFifoWaiterIsNotHeldUpByAMiddlePriorityThread) {
  if (std::thread::hardware_concurrency() < 2) GTEST_SKIP() << "needs a second CPU for the test's own thread";
  pin_to(1);  // this thread stays off CPU 0, where the three contend
  const auto hold = milliseconds(20), spin = milliseconds(200);
  bool realtime = false;
  const auto with_pi = high_waits<telerobot::control::PiMutex>(hold, spin, realtime);
  if (!realtime) GTEST_SKIP() << "SCHED_FIFO is not permitted here";
  const auto with_std = high_waits<std::mutex>(hold, spin, realtime);
  const auto ms = [](steady_clock::duration d) { return duration<double, std::milli>(d).count(); };
  // The reference in the same run: std::mutex makes high wait out middle's spin.
  EXPECT_GT(ms(with_std), 150.0) << "the inversion did not happen: the test proves nothing on this machine";
  EXPECT_LT(ms(with_pi), 50.0) << "high waited " << ms(with_pi) << " ms (std::mutex: " << ms(with_std)
                               << " ms)";
}

TEST(PiMutex, LocksAndUnlocksAsAMutex) {
  telerobot::control::PiMutex m;
  int counter = 0;
  std::thread a([&] {
    for (int i = 0; i < 100000; ++i) {
      std::lock_guard lock(m);
      ++counter;
    }
  });
  for (int i = 0; i < 100000; ++i) {
    std::lock_guard lock(m);
    ++counter;
  }
  a.join();
  EXPECT_EQ(counter, 200000);
  ASSERT_TRUE(m.try_lock());
  bool other = true;
  std::thread([&] { other = m.try_lock(); }).join();
  EXPECT_FALSE(other);  // held here, so not there
  m.unlock();
}
