#pragma once
// Reads from the disk away from the I/O threads: the console's files, records and their
// chunks are read by a small pool of threads of their own, so a disk that hangs (a read that
// never returns) holds up those threads and the requests that wait for them, never the I/O
// threads that answer E-STOP, the streams and every other request.
//
// A job runs on a pool thread and may block on the disk as long as the disk wants; it hands
// its result to the rest of the server through `deliver`, which never runs after stop(): the
// threads a hung disk still holds then are left behind (detached), and when their read
// returns they find the pool stopped and touch nothing but what their job owns (which is
// then never destroyed: it may hold a session of an io_context that is gone). Thread safe.
#include <chrono>
#include <cstddef>
#include <functional>
#include <memory>

namespace telerobot::server {

class DiskPool {
 public:
  // Runs `done` (which must be quick: a post to an executor) unless the pool was stopped;
  // false if it was. What a job calls once its read has returned; it holds the pool's state,
  // not the pool, so a job left behind may call it after the pool is gone.
  using Deliver = std::function<bool(const std::function<void()>& done)>;
  using Job = std::function<void(const Deliver& deliver)>;
  // `threads` 0 runs every job inline in submit() (the fuzzers).
  DiskPool(int threads, std::size_t max_queued);
  ~DiskPool();  // stop(2 s)
  DiskPool(const DiskPool&) = delete;
  DiskPool& operator=(const DiskPool&) = delete;

  // Queues `job`; false (and it is not run) once stopped, or when `max_queued` jobs already
  // wait, unless it is a `continuation` (the next chunk of a file being sent: at most one
  // per connection, and refusing it would cut a response already begun).
  bool submit(Job job, bool continuation = false);
  // Drops the queued jobs, lets the running ones end for up to `wait`, then leaves the rest
  // behind. Idempotent. Returns how many threads are still running: while any is, the process
  // must not run its static destructors (a thread whose read returns would touch them), so it
  // ends with std::_Exit (main.cpp).
  std::size_t stop(std::chrono::milliseconds wait);

  struct Backlog {
    std::size_t jobs = 0;      // queued and running
    double oldest_wait_s = 0;  // since the oldest of them was queued
  };
  Backlog backlog() const;
  std::size_t max_queued() const noexcept { return max_queued_; }

 private:
  struct State;
  std::size_t max_queued_;
  std::shared_ptr<State> state_;  // the threads' too
};

}  // namespace telerobot::server
