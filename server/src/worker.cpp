#include "worker.hpp"

#include <spdlog/spdlog.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

namespace telerobot::server {

Worker::Worker(int threads, std::size_t max_queued, int nice) : max_queued_(max_queued) {
  inline_ = threads <= 0;
  for (int i = 0; i < threads; ++i) threads_.emplace_back([this, nice] { run(nice); });
}

Worker::~Worker() {
  stop();
}

void Worker::run_guarded(const Job& job) noexcept {
  try {
    job();
  } catch (const std::exception& e) {
    spdlog::error("worker job failed: {}", e.what());
  } catch (...) {
    spdlog::error("worker job failed");
  }
}

bool Worker::submit(Job job) {
  if (inline_) {
    run_guarded(job);
    return true;
  }
  {
    std::lock_guard lock(mutex_);
    if (stopped_ || queue_.size() >= max_queued_) return false;
    queue_.push_back(std::move(job));
  }
  wake_.notify_one();
  return true;
}

void Worker::stop() {
  {
    std::lock_guard lock(mutex_);
    if (stopped_ && threads_.empty()) return;
    stopped_ = true;
    queue_.clear();
  }
  wake_.notify_all();
  for (auto& t : threads_)
    if (t.joinable()) t.join();
  threads_.clear();
}

std::size_t Worker::queued() const {
  std::lock_guard lock(mutex_);
  return queue_.size();
}

void Worker::run(int nice) {
  // Planning competes with the I/O threads and, on a machine without SCHED_FIFO, with the
  // control loop itself: it yields to both.
  if (nice != 0) setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), nice);
  for (;;) {
    Job job;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [&] { return stopped_ || !queue_.empty(); });
      if (stopped_) return;
      job = std::move(queue_.front());
      queue_.pop_front();
    }
    run_guarded(job);
  }
}

}  // namespace telerobot::server
