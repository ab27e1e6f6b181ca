// MotionHistory keeps summaries through the codec it is given: the wire codec's survive a
// reload; without a codec nothing is written and old records are listed as unread. Its
// retention keeps the newest motions by count and by bytes. A disk that stalls (a summary
// file that is a FIFO nobody reads) never holds up add(), the list, or the history's end.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <future>
#include <string>
#include <thread>

#include "telerobot/control/motion_history.hpp"
#include "telerobot/wire/json_io.hpp"

namespace telerobot::control {
namespace {

namespace fs = std::filesystem;

class MotionHistoryTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("telerobot-test-history-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // A finished motion as the engine would leave it: its record, then its summary.
  static MotionInfo finish(MotionHistory& history) {
    MotionInfo info;
    info.id = history.next_id();
    info.status = MotionStatus::done;
    info.message = "done";
    info.planned_duration_s = 1.5;
    info.samples = 3;
    MotionSummary summary;
    summary.status = MotionStatus::done;
    summary.completion_time_s = 1.6;
    summary.samples = 3;
    info.summary = summary;
    std::ofstream(history.record_file(info.id)) << "cycle\n1\n2\n3\n";
    history.add(info);
    return info;
  }

  fs::path dir_;
};

// Everything a FIFO's writer writes, once it closes it; opening it for reading lets a writer
// blocked in its open() go on.
std::string drain(const fs::path& fifo) {
  const int fd = ::open(fifo.c_str(), O_RDONLY);
  if (fd < 0) return "open failed";
  std::string text;
  char buf[4096];
  for (ssize_t n; (n = ::read(fd, buf, sizeof buf)) > 0;) text.append(buf, static_cast<std::size_t>(n));
  ::close(fd);
  return text;
}

// Runs `f` on a thread of its own; true if it returned within `limit`. When it did not, the
// FIFO is drained so that it can, and the test fails on the false.
template <class F>
bool returns_within(std::chrono::seconds limit, const fs::path& fifo, F f) {
  std::packaged_task<void()> task(std::move(f));
  auto done = task.get_future();
  std::thread thread(std::move(task));
  const bool in_time = done.wait_for(limit) == std::future_status::ready;
  if (!in_time) drain(fifo);
  thread.join();
  return in_time;
}

TEST_F(MotionHistoryTest, WireCodecSummarySurvivesReload) {
  const MotionInfo info = [&] {
    MotionHistory history(dir_, 10, UINT64_MAX, wire::motion_info_codec());
    return finish(history);
  }();
  const MotionHistory reloaded(dir_, 10, UINT64_MAX, wire::motion_info_codec());
  ASSERT_EQ(reloaded.entries().size(), 1u);
  const MotionInfo back = reloaded.entries().front();
  EXPECT_EQ(back.id, info.id);
  EXPECT_EQ(back.status, MotionStatus::done);
  EXPECT_EQ(back.message, "done");
  ASSERT_TRUE(back.summary.has_value());
  EXPECT_DOUBLE_EQ(back.summary->completion_time_s, 1.6);
  EXPECT_EQ(back.summary->samples, 3u);
}

TEST_F(MotionHistoryTest, WithoutCodecWritesNoSummaryAndListsOldRecordsAsUnread) {
  {
    MotionHistory history(dir_, 10);
    const MotionInfo info = finish(history);
    EXPECT_FALSE(fs::exists(dir_ / (info.id + ".json")));
    ASSERT_TRUE(history.find(info.id).has_value());  // still known to this run
    EXPECT_TRUE(history.find(info.id)->summary.has_value());
  }
  const MotionHistory reloaded(dir_, 10);
  ASSERT_EQ(reloaded.entries().size(), 1u);
  EXPECT_EQ(reloaded.entries().front().status, MotionStatus::failed);
  EXPECT_NE(reloaded.entries().front().message.find("no summary codec"), std::string::npos);
}

TEST_F(MotionHistoryTest, UnreadableSummaryIsListedAsUnfinished) {
  std::string id;
  {
    MotionHistory history(dir_, 10, UINT64_MAX, wire::motion_info_codec());
    id = finish(history).id;
  }
  std::ofstream(dir_ / (id + ".json")) << "{not json";
  const MotionHistory reloaded(dir_, 10, UINT64_MAX, wire::motion_info_codec());
  ASSERT_EQ(reloaded.entries().size(), 1u);
  EXPECT_EQ(reloaded.entries().front().id, id);
  EXPECT_EQ(reloaded.entries().front().status, MotionStatus::failed);
  EXPECT_FALSE(reloaded.entries().front().summary.has_value());
}

TEST_F(MotionHistoryTest, ASummaryTheDiskHoldsUpHoldsUpNeitherAddNorTheListAndIsWrittenWhenItTakesIt) {
  MotionHistory history(dir_, 10, UINT64_MAX, wire::motion_info_codec());
  MotionInfo info;
  info.id = history.next_id();
  info.status = MotionStatus::done;
  info.message = "done";
  std::ofstream(history.record_file(info.id)) << "cycle\n1\n";
  const fs::path summary = dir_ / (info.id + ".json");
  ASSERT_EQ(::mkfifo(summary.c_str(), 0600), 0);  // opening it to write waits for a reader
  EXPECT_TRUE(returns_within(std::chrono::seconds(5), summary, [&] { history.add(info); }))
      << "add() waited for the disk";
  // Listed at once, while the thread is stuck in the summary's open().
  ASSERT_TRUE(history.find(info.id).has_value());
  EXPECT_EQ(history.find(info.id)->status, MotionStatus::done);
  ASSERT_EQ(history.entries().size(), 1u);
  EXPECT_FALSE(history.settle(std::chrono::milliseconds(200)));
  // The stall shows: one summary waiting, for at least as long as settle() waited.
  EXPECT_EQ(history.backlog().jobs, 1u);
  EXPECT_GE(history.backlog().oldest_wait_s, 0.2);
  // The disk takes it: the summary is what was added.
  const std::string text = drain(summary);
  const auto back = wire::motion_info_codec().decode(text);
  ASSERT_TRUE(back.has_value()) << text;
  EXPECT_EQ(back->id, info.id);
  EXPECT_EQ(back->message, "done");
  ASSERT_TRUE(history.settle(std::chrono::seconds(10)));
  EXPECT_TRUE(history.find(info.id)->record_error.empty()) << history.find(info.id)->record_error;
  EXPECT_EQ(history.bytes(), 8u);  // the record's; a FIFO has no size
  EXPECT_EQ(history.backlog().jobs, 0u);
  EXPECT_EQ(history.backlog().oldest_wait_s, 0.0);
}

TEST_F(MotionHistoryTest, AHistoryWhoseDiskStallsEndsWithinItsWaitAndLeavesTheSummaryToItsThread) {
  fs::path summary;
  const auto began = std::chrono::steady_clock::now();
  {
    auto history = std::make_unique<MotionHistory>(dir_, 10, UINT64_MAX, wire::motion_info_codec());
    MotionInfo info;
    info.id = history->next_id();
    info.status = MotionStatus::stopped;
    summary = dir_ / (info.id + ".json");
    ASSERT_EQ(::mkfifo(summary.c_str(), 0600), 0);
    history->add(info);
    EXPECT_TRUE(returns_within(MotionHistory::kCloseWait + std::chrono::seconds(5), summary, [&] {
      history.reset();
    })) << "the destructor waited for the disk";
  }
  const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - began).count();
  EXPECT_GE(waited, 1.9);  // it did wait for the disk, as long as it says
  // The thread it left finishes the summary when the disk takes it.
  const auto back = wire::motion_info_codec().decode(drain(summary));
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->status, MotionStatus::stopped);
}

TEST_F(MotionHistoryTest, RetentionKeepsTheNewestByCountAndByBytesAndRemovesTheOthersFiles) {
  const auto record_of = [&](MotionHistory& history, std::size_t bytes) {
    MotionInfo info;
    info.id = history.next_id();
    info.status = MotionStatus::done;
    std::ofstream(history.record_file(info.id)) << std::string(bytes, 'x');
    history.add(info);
    return info.id;
  };
  const auto on_disk = [&](const std::string& id) {
    return fs::exists(dir_ / (id + ".csv")) || fs::exists(dir_ / (id + ".json"));
  };
  {
    MotionHistory history(dir_, 3, UINT64_MAX, wire::motion_info_codec());
    std::vector<std::string> ids;
    for (int i = 0; i < 5; ++i) ids.push_back(record_of(history, 100));
    ASSERT_EQ(history.entries().size(), 3u);  // by count: at once
    EXPECT_EQ(history.entries().front().id, ids[2]);
    ASSERT_TRUE(history.settle(std::chrono::seconds(10)));
    EXPECT_FALSE(on_disk(ids[0]));
    EXPECT_FALSE(on_disk(ids[1]));
    for (int i = 2; i < 5; ++i) EXPECT_TRUE(fs::exists(dir_ / (ids[i] + ".json"))) << ids[i];
  }
  fs::remove_all(dir_);
  {
    // By bytes: once counted, the oldest go until the rest fit; the newest stays even alone.
    MotionHistory history(dir_, 100, 10000, wire::motion_info_codec());
    const std::string a = record_of(history, 4000);
    const std::string b = record_of(history, 4000);
    const std::string c = record_of(history, 4000);
    ASSERT_TRUE(history.settle(std::chrono::seconds(10)));
    ASSERT_EQ(history.entries().size(), 2u);
    EXPECT_EQ(history.entries().front().id, b);
    EXPECT_FALSE(on_disk(a));
    EXPECT_LE(history.bytes(), 10000u);
    const std::string big = record_of(history, 20000);
    ASSERT_TRUE(history.settle(std::chrono::seconds(10)));
    ASSERT_EQ(history.entries().size(), 1u);
    EXPECT_EQ(history.entries().front().id, big);
    EXPECT_FALSE(on_disk(b));
    EXPECT_FALSE(on_disk(c));
    EXPECT_TRUE(on_disk(big));
  }
  // A restart applies the same to what it finds.
  const MotionHistory reloaded(dir_, 100, 10000, wire::motion_info_codec());
  ASSERT_EQ(reloaded.entries().size(), 1u);
  EXPECT_EQ(reloaded.entries().front().status, MotionStatus::done);
}

}  // namespace
}  // namespace telerobot::control
