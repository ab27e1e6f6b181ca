#pragma once
// A mutex with priority inheritance (PTHREAD_PRIO_INHERIT): while a normal thread holds it and
// a SCHED_FIFO thread waits for it, the holder runs at the waiter's priority. The motion
// engine's lock is taken by the I/O threads (API calls) and by the feeder, which runs
// SCHED_FIFO just below the loop; with std::mutex, an I/O thread preempted by any busy
// process while it held the lock kept the feeder, and so the loop's input FIFO, waiting.
// Lockable: use it with std::lock_guard / std::unique_lock.
#include <pthread.h>

#include <system_error>

namespace telerobot::control {

class PiMutex {
 public:
  PiMutex() {
    pthread_mutexattr_t attr;
    pthread_mutexattr_init(&attr);
    int rc = pthread_mutexattr_setprotocol(&attr, PTHREAD_PRIO_INHERIT);
    if (rc == 0) rc = pthread_mutex_init(&m_, &attr);
    pthread_mutexattr_destroy(&attr);
    if (rc != 0)
      throw std::system_error(rc, std::generic_category(), "pthread_mutex_init (PTHREAD_PRIO_INHERIT)");
  }
  ~PiMutex() { pthread_mutex_destroy(&m_); }
  PiMutex(const PiMutex&) = delete;
  PiMutex& operator=(const PiMutex&) = delete;

  void lock() {
    if (const int rc = pthread_mutex_lock(&m_); rc != 0)
      throw std::system_error(rc, std::generic_category(), "pthread_mutex_lock");
  }
  bool try_lock() noexcept { return pthread_mutex_trylock(&m_) == 0; }
  void unlock() noexcept { pthread_mutex_unlock(&m_); }

 private:
  pthread_mutex_t m_;
};

}  // namespace telerobot::control
