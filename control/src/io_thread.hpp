#pragma once
// A thread for disk work (records, summaries): a small stack, so that mlockall(MCL_FUTURE)
// does not lock 8 MiB for it, and SCHED_OTHER whatever its creator's policy, so that the
// disk's waits are never a real-time thread's. The thread owns `arg` (a heap-allocated
// shared_ptr to its state, which `entry` deletes): a caller that stops waiting for it can
// detach it and let it finish on its own.
#include <pthread.h>
#include <sched.h>

#include <cstddef>

namespace telerobot::control {

inline constexpr std::size_t kIoThreadStack = 256 * 1024;  // fprintf's and ofstream's needs

// pthread_create's result: 0, or the error (the thread did not start).
inline int start_io_thread(pthread_t& thread, void* (*entry)(void*), void* arg) {
  pthread_attr_t attr;
  pthread_attr_init(&attr);
  pthread_attr_setstacksize(&attr, kIoThreadStack);
  pthread_attr_setinheritsched(&attr, PTHREAD_EXPLICIT_SCHED);
  pthread_attr_setschedpolicy(&attr, SCHED_OTHER);
  sched_param sp{};
  sp.sched_priority = 0;
  pthread_attr_setschedparam(&attr, &sp);
  const int rc = pthread_create(&thread, &attr, entry, arg);
  pthread_attr_destroy(&attr);
  return rc;
}

}  // namespace telerobot::control
