// Threads' stacks (rt::set_default_thread_stack): glibc gives every thread an 8 MiB stack unless
// told otherwise, and the loop's mlockall locks each one whole. telerobotd sets a smaller
// default first thing. (Each test runs in a process of its own under ctest: the first reads
// glibc's default before changing it.)
#include <gtest/gtest.h>
#include <pthread.h>

#include <thread>

#include "telerobot/rt/rt_thread.hpp"

namespace rt = telerobot::rt;

namespace {
std::size_t stack_of_a_new_thread() {
  std::size_t size = 0;
  std::thread([&] {
    pthread_attr_t attr;
    ASSERT_EQ(pthread_getattr_np(pthread_self(), &attr), 0);
    ASSERT_EQ(pthread_attr_getstacksize(&attr, &size), 0);
    pthread_attr_destroy(&attr);
  }).join();
  return size;
}
}  // namespace

TEST(ThreadStack, ThreadsStartedAfterwardsGetTheSmallerStack) {
  const std::size_t before = stack_of_a_new_thread();
  ASSERT_EQ(rt::set_default_thread_stack(rt::kDefaultThreadStack), "");
  const std::size_t after = stack_of_a_new_thread();
  EXPECT_GE(after, rt::kDefaultThreadStack);
  EXPECT_LT(after, rt::kDefaultThreadStack + 64 * 1024) << "glibc rounds to pages at most";
  EXPECT_LT(after, before) << "glibc's default (RLIMIT_STACK) was " << before;
}

TEST(ThreadStack, ASizeTooSmallIsRefusedWithAReasonAndChangesNothing) {
  ASSERT_EQ(rt::set_default_thread_stack(rt::kDefaultThreadStack), "");
  const std::string why = rt::set_default_thread_stack(1024);
  EXPECT_NE(why, "");
  EXPECT_NE(why.find("1024 bytes"), std::string::npos) << why;
  const std::size_t after = stack_of_a_new_thread();
  EXPECT_GE(after, rt::kDefaultThreadStack);
  EXPECT_LT(after, rt::kDefaultThreadStack + 64 * 1024);
}
