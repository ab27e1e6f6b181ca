// The disk's threads (server/src/disk_pool.hpp): a job that blocks (a hung disk) holds up its
// thread only; the queue is bounded, except for a file's next chunk; nothing is delivered
// after stop(), which returns in bounded time with jobs still blocked, leaving them behind.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "disk_pool.hpp"

using telerobot::server::DiskPool;
using namespace std::chrono_literals;

namespace {

// A disk that answers when told to.
struct Gate {
  std::mutex m;
  std::condition_variable cv;
  bool open = false;
  void wait() {
    std::unique_lock l(m);
    cv.wait(l, [&] { return open; });
  }
  void release() {
    {
      std::lock_guard l(m);
      open = true;
    }
    cv.notify_all();
  }
};

}  // namespace

TEST(DiskPool, BlockedJobsHoldOnlyTheirThreadsAndTheQueueIsBoundedButForContinuations) {
  auto gate = std::make_shared<Gate>();
  DiskPool pool(2, 3);
  std::atomic<int> started{0};
  std::atomic<int> delivered{0};
  for (int i = 0; i < 2; ++i) {
    ASSERT_TRUE(pool.submit([&, gate](const DiskPool::Deliver& deliver) {
      ++started;
      gate->wait();
      deliver([&] { ++delivered; });
    }));
  }
  for (auto t0 = std::chrono::steady_clock::now(); started < 2 && std::chrono::steady_clock::now() - t0 < 5s;)
    std::this_thread::sleep_for(1ms);
  ASSERT_EQ(started, 2);
  // Both threads wait on the "disk": three more are queued, the fourth is refused, and the
  // next chunk of a file being sent is taken all the same.
  const auto quick = [&](const DiskPool::Deliver& deliver) { deliver([&] { ++delivered; }); };
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(pool.submit(quick));
  EXPECT_FALSE(pool.submit(quick)) << "a full queue refuses";
  EXPECT_TRUE(pool.submit(quick, true)) << "a continuation";
  std::this_thread::sleep_for(50ms);
  const DiskPool::Backlog b = pool.backlog();
  EXPECT_EQ(b.jobs, 6u);
  EXPECT_GE(b.oldest_wait_s, 0.04);
  EXPECT_EQ(delivered, 0);
  gate->release();  // the disk answers
  // A job's delivery runs inside the job, so the last job may still count as running for a
  // moment after its delivery: wait for both.
  for (auto t0 = std::chrono::steady_clock::now();
       (delivered < 6 || pool.backlog().jobs != 0) && std::chrono::steady_clock::now() - t0 < 5s;)
    std::this_thread::sleep_for(1ms);
  EXPECT_EQ(delivered, 6);
  EXPECT_EQ(pool.backlog().jobs, 0u);
  EXPECT_EQ(pool.backlog().oldest_wait_s, 0.0);
}

TEST(DiskPool, StopReturnsWithJobsStillBlockedAndNothingIsDeliveredAfterItEvenWithThePoolGone) {
  auto gate = std::make_shared<Gate>();
  auto delivered = std::make_shared<std::atomic<int>>(0);
  auto refused = std::make_shared<std::atomic<int>>(0);
  auto pool = std::make_unique<DiskPool>(1, 4);
  ASSERT_TRUE(pool->submit([gate, delivered, refused](const DiskPool::Deliver& deliver) {
    gate->wait();
    if (!deliver([&] { ++*delivered; })) ++*refused;
  }));
  std::this_thread::sleep_for(20ms);
  const auto t0 = std::chrono::steady_clock::now();
  pool->stop(200ms);
  const double stop_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GE(stop_s, 0.18);
  EXPECT_LT(stop_s, 2.0);
  EXPECT_FALSE(pool->submit([](const DiskPool::Deliver&) {})) << "stopped";
  pool.reset();  // the pool is gone; its thread still waits on the "disk"
  gate->release();
  for (auto t1 = std::chrono::steady_clock::now();
       *refused < 1 && std::chrono::steady_clock::now() - t1 < 5s;)
    std::this_thread::sleep_for(1ms);
  EXPECT_EQ(*refused, 1) << "the job left behind ran to its end";
  EXPECT_EQ(*delivered, 0) << "nothing delivered after stop()";
}
