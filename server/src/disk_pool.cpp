#include "disk_pool.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

namespace telerobot::server {

namespace {
using Clock = std::chrono::steady_clock;

// The jobs left behind by stop(), kept for the rest of the process and never destroyed: what
// they hold (a session, its socket) may belong to an io_context that is gone. Kept here
// rather than dropped, so that they stay reachable (a leak checker sees them as kept).
void keep_for_good(DiskPool::Job job) {
  static std::mutex mutex;
  static auto* kept = new std::vector<DiskPool::Job>;
  std::lock_guard lock(mutex);
  kept->push_back(std::move(job));
}
}  // namespace

struct DiskPool::State {
  struct Queued {
    Job job;
    Clock::time_point since;
  };
  mutable std::mutex mutex;
  std::condition_variable wake;  // a job, or stop
  std::condition_variable idle;  // a thread ended
  std::deque<Queued> queue;
  std::vector<Clock::time_point> running;  // when each running job was queued
  bool stopped = false;
  bool inline_jobs = false;
  int threads_alive = 0;
  // deliver() runs under it, and stop() sets `stopped` under it: no delivery after stop().
  mutable std::mutex deliver_mutex;
  bool delivering_stopped = false;

  static bool deliver(const std::shared_ptr<State>& self, const std::function<void()>& done) {
    std::lock_guard lock(self->deliver_mutex);
    if (self->delivering_stopped) return false;
    done();
    return true;
  }

  static void run_guarded(const std::shared_ptr<State>& self, const Job& job) noexcept {
    try {
      job([self](const std::function<void()>& done) { return deliver(self, done); });
    } catch (const std::exception& e) {
      spdlog::error("disk read failed: {}", e.what());
    } catch (...) {
      spdlog::error("disk read failed");
    }
  }

  static void run(const std::shared_ptr<State>& self) {
    State& s = *self;
    std::unique_lock lock(s.mutex);
    for (;;) {
      s.wake.wait(lock, [&] { return s.stopped || !s.queue.empty(); });
      if (s.stopped) break;
      Queued q = std::move(s.queue.front());
      s.queue.pop_front();
      s.running.push_back(q.since);
      lock.unlock();
      run_guarded(self, q.job);
      lock.lock();
      s.running.erase(std::find(s.running.begin(), s.running.end(), q.since));
      if (s.stopped) {
        keep_for_good(std::move(q.job));  // left behind by stop(); the process is ending
        break;
      }
      lock.unlock();
      q.job = nullptr;  // what it holds goes now, not at the next job
      lock.lock();
    }
    --s.threads_alive;
    s.idle.notify_all();
  }
};

DiskPool::DiskPool(int threads, std::size_t max_queued)
    : max_queued_(max_queued), state_(std::make_shared<State>()) {
  state_->inline_jobs = threads <= 0;
  for (int i = 0; i < threads; ++i) {
    {
      std::lock_guard lock(state_->mutex);
      ++state_->threads_alive;
    }
    std::thread([s = state_] { State::run(s); }).detach();  // stop() waits for them, bounded
  }
}

DiskPool::~DiskPool() {
  stop(std::chrono::seconds(2));
}

bool DiskPool::submit(Job job, bool continuation) {
  State& s = *state_;
  if (s.inline_jobs) {
    {
      std::lock_guard lock(s.deliver_mutex);
      if (s.delivering_stopped) return false;
    }
    State::run_guarded(state_, job);
    return true;
  }
  {
    std::lock_guard lock(s.mutex);
    if (s.stopped || (!continuation && s.queue.size() >= max_queued_)) return false;
    s.queue.push_back({std::move(job), Clock::now()});
  }
  s.wake.notify_one();
  return true;
}

std::size_t DiskPool::stop(std::chrono::milliseconds wait) {
  State& s = *state_;
  {
    std::lock_guard lock(s.deliver_mutex);
    s.delivering_stopped = true;
  }
  std::unique_lock lock(s.mutex);
  if (s.stopped) return static_cast<std::size_t>(s.threads_alive);  // waited once already
  s.stopped = true;
  s.queue.clear();
  s.wake.notify_all();
  if (!s.idle.wait_for(lock, wait, [&] { return s.threads_alive == 0; }))
    spdlog::warn("{} disk reads still wait for the disk: left behind", s.running.size());
  return static_cast<std::size_t>(s.threads_alive);
}

DiskPool::Backlog DiskPool::backlog() const {
  const State& s = *state_;
  std::lock_guard lock(s.mutex);
  Backlog b;
  b.jobs = s.queue.size() + s.running.size();
  std::optional<Clock::time_point> oldest;
  for (const auto& t : s.running)
    if (!oldest || t < *oldest) oldest = t;
  if (!s.queue.empty() && (!oldest || s.queue.front().since < *oldest)) oldest = s.queue.front().since;
  if (oldest) b.oldest_wait_s = std::chrono::duration<double>(Clock::now() - *oldest).count();
  return b;
}

}  // namespace telerobot::server
