// MotionHistory keeps summaries through the codec it is given: the wire codec's survive a
// reload; without a codec nothing is written and old records are listed as unread.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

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

TEST_F(MotionHistoryTest, WireCodecSummarySurvivesReload) {
  const MotionInfo info = [&] {
    MotionHistory history(dir_, 10, UINT64_MAX, wire::motion_info_codec());
    return finish(history);
  }();
  const MotionHistory reloaded(dir_, 10, UINT64_MAX, wire::motion_info_codec());
  ASSERT_EQ(reloaded.entries().size(), 1u);
  const MotionInfo& back = reloaded.entries().front();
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

}  // namespace
}  // namespace telerobot::control
