// A motion's record when it cannot be written to its end (the server's disk full): the
// writer says why and keeps only whole rows from before the failure; the engine says so in
// the motion's info and an event, the motion itself goes on, and the next motion's record
// is written whole.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "telerobot/control/lockstep.hpp"
#include "telerobot/control/motion_history.hpp"
#include "telerobot/control/record.hpp"
#include "telerobot/wire/json_io.hpp"

using namespace telerobot;
namespace fs = std::filesystem;

namespace {

arm::RobotConfig robot() {
  return arm::RobotConfig::load(TELEROBOT_SOURCE_DIR "/config/robot.json");
}

rt::Measurement row(uint64_t cycle) {
  rt::Measurement m{};
  m.cycle = cycle;
  for (std::size_t i = 0; i < 3; ++i) {
    m.q_ref[i] = 0.1 * static_cast<double>(i) + 1e-6 * static_cast<double>(cycle);
    m.q[i] = m.q_ref[i] - 1e-7;
  }
  return m;
}

std::vector<std::string> lines_of(const fs::path& file, bool& ends_with_newline) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  const std::string s = text.str();
  ends_with_newline = !s.empty() && s.back() == '\n';
  std::vector<std::string> lines;
  std::istringstream split(s);
  for (std::string line; std::getline(split, line);) lines.push_back(line);
  return lines;
}

uint64_t cycle_of(const std::string& line) {
  return std::stoull(line.substr(0, line.find(',')));
}

// The whole-row check a user of the CSV makes: the header, then rows of 20 fields with
// contiguous cycles, the last one ended.
void expect_whole_rows(const std::vector<std::string>& lines, bool ends_with_newline) {
  ASSERT_GE(lines.size(), 2u);
  EXPECT_EQ(lines.front(), control::RecordWriter::kHeader);
  EXPECT_TRUE(ends_with_newline) << "the last row is cut: " << lines.back();
  const uint64_t first = cycle_of(lines[1]);
  for (std::size_t k = 1; k < lines.size(); ++k) {
    ASSERT_EQ(std::count(lines[k].begin(), lines[k].end(), ','), 19) << "row " << k << ": " << lines[k];
    ASSERT_EQ(cycle_of(lines[k]), first + (k - 1)) << "row " << k;
  }
}

}  // namespace

// RLIMIT_FSIZE stands in for a full disk: writes past the limit fail (EFBIG) as they would
// with ENOSPC, at a size the test chooses.
TEST(RecordWriter, AFailedWriteIsSaidAndTheFileKeepsOnlyWholeRowsFromBeforeIt) {
  const fs::path file = fs::temp_directory_path() / ("telerobot-test-record-" + std::to_string(::getpid()));
  constexpr rlim_t kLimit = 150000;  // bytes: about 800 rows
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  rlimit old_limit{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &old_limit), 0);
  rlimit limit = old_limit;
  limit.rlim_cur = kLimit;
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &limit), 0);
  std::string error;
  uint64_t failed_at = 0;
  {
    control::RecordWriter writer(file);
    for (uint64_t cycle = 0; cycle < 5000; ++cycle) {
      writer.write(row(cycle), 0.001 * static_cast<double>(cycle), control::RecordPhase::motion,
                   Vec3(0.2, 0, 0.3), Vec3(0.2, 0, 0.3));
      if (cycle % 100 == 0) writer.flush();
      if (!writer.error().empty() && failed_at == 0) failed_at = cycle;
    }
    error = writer.error();
    writer.close();
    EXPECT_EQ(writer.error(), error);  // closing adds nothing after the first failure
  }
  ::setrlimit(RLIMIT_FSIZE, &old_limit);
  std::signal(SIGXFSZ, old_handler);

  EXPECT_EQ(error, std::strerror(EFBIG));
  EXPECT_GT(failed_at, 0u);
  bool newline = false;
  const std::vector<std::string> lines = lines_of(file, newline);
  expect_whole_rows(lines, newline);
  EXPECT_EQ(cycle_of(lines.at(1)), 0u);
  EXPECT_LE(fs::file_size(file), kLimit);
  // Every row flushed before the failure is kept: at most the 100 cycles since the last
  // flush, and those the 64 KB buffer held, are lost.
  EXPECT_GE(lines.size() - 1, 500u);
  EXPECT_LE(lines.size() - 1, failed_at + 1);
  fs::remove(file);
}

TEST(RecordWriter, AFileThatTakesNothingFailsAtTheFirstFlush) {
  control::RecordWriter writer("/dev/full");
  EXPECT_EQ(writer.error(), std::strerror(ENOSPC));  // the header is flushed at once
  writer.write(row(0), 0.0, control::RecordPhase::motion, Vec3::Zero(), Vec3::Zero());
  writer.flush();
  writer.close();
  EXPECT_EQ(writer.error(), std::strerror(ENOSPC));
}

TEST(MotionRecord, AMotionWhoseRecordCannotBeWrittenGoesOnSaysWhyAndTheNextIsRecordedWhole) {
  control::EngineOptions options;
  options.records_dir =
      fs::temp_directory_path() / ("telerobot-test-record-engine-" + std::to_string(::getpid()));
  options.motion_info_codec = wire::motion_info_codec();
  fs::remove_all(options.records_dir);

  const arm::RobotConfig config = robot();
  planner::MotionRequest request;
  request.mode = planner::Mode::high;
  request.velocity_m_s = 0.05;
  request.allowance_m = 0.002;
  const Vec3 start = arm::Kinematics(config).forward(config.home);
  request.waypoints = {start, start + Vec3(0.03, 0.0, -0.02)};

  std::vector<control::Event> events;
  auto collect = [&](const control::PumpOutput& out) {
    events.insert(events.end(), out.events.begin(), out.events.end());
  };
  {
    control::LockstepSystem system(config, options, config.home);
    // The first motion's record goes to a device that is always full.
    fs::create_symlink("/dev/full", options.records_dir / "m-000001.csv");
    const control::MotionInfo first = system.run(request, 60.0, collect);
    ASSERT_EQ(first.id, "m-000001");
    EXPECT_EQ(first.status, control::MotionStatus::done) << first.message;
    ASSERT_TRUE(first.summary.has_value());
    EXPECT_NE(first.record_error.find(std::strerror(ENOSPC)), std::string::npos) << first.record_error;
    EXPECT_EQ(system.engine().record_failures(), 1u);
    std::size_t said = 0;
    for (const auto& e : events) {
      if (e.event == "record_failed") {
        ++said;
        EXPECT_EQ(e.motion_id, first.id);
        EXPECT_EQ(e.message, first.record_error);
      }
    }
    EXPECT_EQ(said, 1u);  // once, not every cycle
    EXPECT_EQ(wire::to_json(first).value("record_error", ""), first.record_error);

    // The way back reverses the step: a motion of its own, with a record of its own.
    request.waypoints = {request.waypoints.back(), start};
    const control::MotionInfo second = system.run(request, 60.0, collect);
    EXPECT_EQ(second.status, control::MotionStatus::done) << second.message;
    EXPECT_TRUE(second.record_error.empty()) << second.record_error;
    EXPECT_FALSE(wire::to_json(second).contains("record_error"));
    EXPECT_EQ(system.engine().record_failures(), 1u);
    bool newline = false;
    const std::vector<std::string> lines = lines_of(*system.engine().record_path(second.id), newline);
    expect_whole_rows(lines, newline);
  }
  // What was said survives a restart (the history's summaries).
  {
    control::LockstepSystem restarted(config, options, config.home);
    const auto first = restarted.engine().motion("m-000001");
    ASSERT_TRUE(first.has_value());
    EXPECT_NE(first->record_error.find(std::strerror(ENOSPC)), std::string::npos);
  }
  fs::remove_all(options.records_dir);
}

TEST(MotionRecord, ASummaryTheDiskCannotTakeIsSaidInTheMotionKeptInMemory) {
  const fs::path dir =
      fs::temp_directory_path() / ("telerobot-test-record-summary-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  control::MotionHistory history(dir, 10, UINT64_MAX, wire::motion_info_codec());
  control::MotionInfo info;
  info.id = history.next_id();
  info.status = control::MotionStatus::done;
  std::ofstream(history.record_file(info.id)) << control::RecordWriter::kHeader << "\n";
  fs::create_symlink("/dev/full", dir / (info.id + ".json"));
  history.add(info);
  const auto kept = history.find(info.id);
  ASSERT_TRUE(kept.has_value());
  EXPECT_EQ(kept->status, control::MotionStatus::done);
  EXPECT_NE(kept->record_error.find("its summary could not be saved"), std::string::npos)
      << kept->record_error;
  fs::remove_all(dir);
}
