#pragma once
// Slow work (planning, reading records) away from the I/O threads, so that the threads that
// answer E-STOP are never busy: a fixed pool of threads at a lower CPU priority and a
// bounded queue. A full queue refuses the job instead of growing. Thread safe.
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace telerobot::server {

class Worker {
 public:
  using Job = std::function<void()>;
  // `threads` 0 runs every job inline in submit() (lockstep tests and fuzzing). `nice` is
  // added to each worker thread's nice value (Linux: per thread).
  Worker(int threads, std::size_t max_queued, int nice = 5);
  ~Worker();  // stop()
  Worker(const Worker&) = delete;
  Worker& operator=(const Worker&) = delete;

  // Queues `job`; false (and the job is not run) when the queue is full or stopped. Jobs
  // must not throw; a job that does is logged and dropped.
  bool submit(Job job);
  // Lets running jobs end, drops queued ones, joins the threads. Idempotent.
  void stop();

  std::size_t queued() const;
  std::size_t max_queued() const noexcept { return max_queued_; }

 private:
  void run(int nice);
  static void run_guarded(const Job& job) noexcept;

  std::size_t max_queued_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<Job> queue_;
  bool stopped_ = false;
  bool inline_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace telerobot::server
