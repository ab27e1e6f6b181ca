// A motion's record when it cannot be written to its end (the server's disk full): the
// writer says why and keeps only whole rows from before the failure; the engine says so in
// the motion's info and an event, the motion itself goes on, and the next motion's record
// is written whole.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <future>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "telerobot/control/lockstep.hpp"
#include "telerobot/control/motion_history.hpp"
#include "telerobot/control/record.hpp"
#include "telerobot/error.hpp"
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

std::vector<std::string> lines_of_text(const std::string& s, bool& ends_with_newline) {
  ends_with_newline = !s.empty() && s.back() == '\n';
  std::vector<std::string> lines;
  std::istringstream split(s);
  for (std::string line; std::getline(split, line);) lines.push_back(line);
  return lines;
}

std::vector<std::string> lines_of(const fs::path& file, bool& ends_with_newline) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return lines_of_text(text.str(), ends_with_newline);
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

// Engine options whose records go to a fresh directory of this test's.
control::EngineOptions engine_options(const std::string& name) {
  control::EngineOptions options;
  options.records_dir =
      fs::temp_directory_path() / ("telerobot-test-record-" + name + "-" + std::to_string(::getpid()));
  options.motion_info_codec = wire::motion_info_codec();
  fs::remove_all(options.records_dir);
  return options;
}

// A 3.6 cm step from home, about 0.8 s at 0.05 m/s.
planner::MotionRequest step_from_home(const arm::RobotConfig& config) {
  planner::MotionRequest request;
  request.mode = planner::Mode::high;
  request.velocity_m_s = 0.05;
  request.allowance_m = 0.002;
  const Vec3 start = arm::Kinematics(config).forward(config.home);
  request.waypoints = {start, start + Vec3(0.03, 0.0, -0.02)};
  return request;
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
  {
    control::RecordWriter writer(file);
    for (uint64_t cycle = 0; cycle < 5000; ++cycle) {
      writer.write(row(cycle), 0.001 * static_cast<double>(cycle), control::RecordPhase::motion,
                   Vec3(0.2, 0, 0.3), Vec3(0.2, 0, 0.3));
      if (cycle % 100 == 0) writer.flush();
    }
    writer.close();  // everything queued is written, or meets the failure
    error = writer.error();
    EXPECT_FALSE(writer.fell_behind());  // the file failed, not the disk's pace
    writer.close();
    EXPECT_EQ(writer.error(), error);  // closing again adds nothing
  }
  ::setrlimit(RLIMIT_FSIZE, &old_limit);
  std::signal(SIGXFSZ, old_handler);

  EXPECT_EQ(error, std::strerror(EFBIG));
  bool newline = false;
  const std::vector<std::string> lines = lines_of(file, newline);
  expect_whole_rows(lines, newline);
  EXPECT_EQ(cycle_of(lines.at(1)), 0u);
  EXPECT_LE(fs::file_size(file), kLimit);
  // Every row flushed before the failure is kept: at most the rows since the last flush,
  // and those the 64 KB buffer held, are lost; the rest, past the limit, are not there.
  EXPECT_GE(lines.size() - 1, 500u);
  EXPECT_LT(lines.size() - 1, 1000u);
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

// A disk that stops taking data (here a pipe nobody reads) holds up the record's own thread,
// never the caller's: write() returns at once whatever the file does, and a disk that falls
// further behind than the queue ends the record with every row queued before, whole.
TEST(RecordWriter, AStalledDiskNeverHoldsUpTheWriterAndEndsTheRecordWhenItFallsTooFarBehind) {
  const fs::path file =
      fs::temp_directory_path() / ("telerobot-test-record-pipe-" + std::to_string(::getpid()));
  fs::remove(file);
  ASSERT_EQ(::mkfifo(file.c_str(), 0600), 0) << std::strerror(errno);
  const int reader = ::open(file.c_str(), O_RDONLY | O_NONBLOCK);  // opened, never read until the end
  ASSERT_GE(reader, 0) << std::strerror(errno);
  constexpr std::size_t kQueue = 2000;
  std::string drained;
  std::string error_while_stalled;
  {
    control::RecordWriter writer(file, kQueue);
    // 170 bytes a row: the pipe's 64 KB stall the writing thread after ~400 rows, the queue
    // fills up, and the rest do not fit.
    for (uint64_t cycle = 0; cycle < 20000; ++cycle) {
      writer.write(row(cycle), 0.001 * static_cast<double>(cycle), control::RecordPhase::motion, Vec3::Zero(),
                   Vec3::Zero());
      if (cycle % 100 == 0) writer.flush();
      if (cycle % 1000 == 999) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    // The failure is said while the writing thread still waits for the pipe.
    for (int i = 0; i < 200 && writer.error().empty(); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    error_while_stalled = writer.error();
    EXPECT_TRUE(writer.fell_behind());
    // Now the disk comes back: read everything, while close() writes the rest.
    const int fd = ::open(file.c_str(), O_RDONLY);  // a reader that reads, before the first goes
    ASSERT_GE(fd, 0) << std::strerror(errno);
    std::thread drain([&] {
      char buf[65536];
      for (ssize_t n; (n = ::read(fd, buf, sizeof buf)) > 0 || (n < 0 && errno == EINTR);) {
        if (n > 0) drained.append(buf, static_cast<std::size_t>(n));
      }
      ::close(fd);
    });
    ::close(reader);
    writer.close();
    drain.join();
    EXPECT_EQ(writer.error(), error_while_stalled);
  }
  fs::remove(file);
  EXPECT_NE(error_while_stalled.find("did not keep up"), std::string::npos) << error_while_stalled;
  bool newline = false;
  const std::vector<std::string> lines = lines_of_text(drained, newline);
  expect_whole_rows(lines, newline);
  EXPECT_EQ(cycle_of(lines.at(1)), 0u);
  // Every row queued is there, and none after: the record ends where the error says, about
  // the queue's length in.
  const std::size_t at = error_while_stalled.find("ends at cycle ");
  ASSERT_NE(at, std::string::npos) << error_while_stalled;
  EXPECT_EQ(cycle_of(lines.back()) + 1, std::stoull(error_while_stalled.substr(at + 14)));
  EXPECT_GE(lines.size() - 1, kQueue - 1);
  EXPECT_LT(lines.size() - 1, 20000u);
}

// The disk stalls at a motion's end: close() (which the feeder calls) gives up after a
// second and says so, and the rows follow when the disk takes them.
TEST(RecordWriter, AStalledDiskHoldsUpClosingASecondAtMostAndTheRowsFollowWhenItTakesThem) {
  const fs::path file =
      fs::temp_directory_path() / ("telerobot-test-record-close-" + std::to_string(::getpid()));
  fs::remove(file);
  ASSERT_EQ(::mkfifo(file.c_str(), 0600), 0) << std::strerror(errno);
  const int reader = ::open(file.c_str(), O_RDONLY | O_NONBLOCK);  // holds it open, reads nothing yet
  ASSERT_GE(reader, 0) << std::strerror(errno);
  constexpr uint64_t kRows = 1500;  // more than the pipe takes, fewer than the queue
  std::string error;
  {
    control::RecordWriter writer(file);
    for (uint64_t cycle = 0; cycle < kRows; ++cycle) {
      writer.write(row(cycle), 0.001 * static_cast<double>(cycle), control::RecordPhase::motion, Vec3::Zero(),
                   Vec3::Zero());
    }
    writer.close();  // returns though the disk takes nothing more
    error = writer.error();
    EXPECT_TRUE(writer.fell_behind());
  }
  EXPECT_NE(error.find("the disk stalled"), std::string::npos) << error;
  // The disk comes back: the thread writes the rest and closes the file (the end of the data).
  std::string drained;
  char buf[65536];
  ::fcntl(reader, F_SETFL, 0);  // blocking: read to the end
  for (ssize_t n; (n = ::read(reader, buf, sizeof buf)) > 0 || (n < 0 && errno == EINTR);) {
    if (n > 0) drained.append(buf, static_cast<std::size_t>(n));
  }
  ::close(reader);
  fs::remove(file);
  bool newline = false;
  const std::vector<std::string> lines = lines_of_text(drained, newline);
  expect_whole_rows(lines, newline);
  EXPECT_EQ(lines.size() - 1, kRows);
}

TEST(RecordWriter, ARecordTheDiskDoesNotCreateWithinASecondIsRefusedAndLeavesNoFile) {
  // Opening a FIFO nobody reads to write blocks, as creating a file on a stalled disk does.
  const fs::path file =
      fs::temp_directory_path() / ("telerobot-test-record-open-" + std::to_string(::getpid()));
  fs::remove(file);
  ASSERT_EQ(::mkfifo(file.c_str(), 0600), 0) << std::strerror(errno);
  std::packaged_task<std::string()> open_it([&file] {
    try {
      control::RecordWriter writer(file);
      return std::string("opened");
    } catch (const Error& e) {
      return e.code() + " " + std::to_string(static_cast<int>(e.kind())) + ": " + e.what();
    }
  });
  auto said = open_it.get_future();
  const auto began = std::chrono::steady_clock::now();
  std::thread opener(std::move(open_it));
  const bool in_time = said.wait_for(std::chrono::seconds(5)) == std::future_status::ready;
  const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - began).count();
  // The disk answers: the writer's thread gets the file and, the record refused, removes it.
  const int reader = ::open(file.c_str(), O_RDONLY);
  ASSERT_GE(reader, 0) << std::strerror(errno);
  opener.join();
  ASSERT_TRUE(in_time) << "the constructor waited for the disk";
  const std::string error = said.get();
  EXPECT_GE(waited, 0.9);
  EXPECT_EQ(error.rfind("record_failed " + std::to_string(static_cast<int>(ErrorKind::unavailable)), 0), 0u)
      << error;
  EXPECT_NE(error.find("did not answer within 1 s"), std::string::npos) << error;
  EXPECT_NE(error.find("Check the disk"), std::string::npos) << error;
  std::string got;
  char buf[4096];
  for (ssize_t n; (n = ::read(reader, buf, sizeof buf)) > 0;) got.append(buf, static_cast<std::size_t>(n));
  ::close(reader);
  EXPECT_EQ(got, "") << "a refused record is not written";
  bool gone = false;
  for (int i = 0; i < 500 && !gone; ++i) {
    gone = !fs::exists(file);
    if (!gone) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_TRUE(gone) << "the refused record's file is left";
  fs::remove(file);
}

TEST(RecordWriter, ARecordEndsAtItsSizeLimitWithTheLastWholeRowThatFits) {
  const fs::path file =
      fs::temp_directory_path() / ("telerobot-test-record-limit-" + std::to_string(::getpid()) + ".csv");
  constexpr uint64_t kLimit = 4096;
  std::string error;
  {
    control::RecordWriter writer(file, control::RecordWriter::kDefaultQueueRows, kLimit);
    for (uint64_t cycle = 0; cycle < 1000; ++cycle) {
      writer.write(row(cycle), 0.001 * static_cast<double>(cycle), control::RecordPhase::motion, Vec3::Zero(),
                   Vec3::Zero());
    }
    writer.close();
    error = writer.error();
    EXPECT_TRUE(writer.reached_limit());
    EXPECT_FALSE(writer.fell_behind());
  }
  const auto size = fs::file_size(file);
  EXPECT_LE(size, kLimit);
  bool newline = false;
  const std::vector<std::string> lines = lines_of(file, newline);
  expect_whole_rows(lines, newline);
  ASSERT_GE(lines.size(), 3u);
  const uint64_t last = cycle_of(lines.back());
  // The next row would not have fitted, and the error names it.
  EXPECT_GT(size + lines.back().size() + 1, kLimit);
  EXPECT_NE(error.find("size limit of 4096 bytes at cycle " + std::to_string(last + 1) + ","),
            std::string::npos)
      << error;
  fs::remove(file);
}

TEST(MotionRecord, AMotionWhoseRecordReachesItsSizeLimitGoesOnAndSaysHowToRecordLongerOnes) {
  control::EngineOptions options = engine_options("cap");
  options.record_max_bytes = 50000;  // about 250 rows of a motion of more than 700
  const arm::RobotConfig config = robot();
  const planner::MotionRequest request = step_from_home(config);
  std::vector<control::Event> events;
  {
    control::LockstepSystem system(config, options, config.home);
    const control::MotionInfo info = system.run(request, 60.0, [&](const control::PumpOutput& out) {
      events.insert(events.end(), out.events.begin(), out.events.end());
    });
    EXPECT_EQ(info.status, control::MotionStatus::done) << info.message;
    ASSERT_TRUE(info.summary.has_value());
    EXPECT_GT(info.summary->samples, 700u);
    EXPECT_EQ(
        info.record_error.rfind("the record ends early (the record reached its size limit of 50000 bytes", 0),
        0u)
        << info.record_error;
    EXPECT_NE(info.record_error.find("Raise records.max_record_bytes"), std::string::npos)
        << info.record_error;
    EXPECT_EQ(info.record_error.find("Free space"), std::string::npos) << info.record_error;
    EXPECT_EQ(system.engine().record_failures(), 1u);
    EXPECT_EQ(std::count_if(events.begin(), events.end(),
                            [](const control::Event& e) { return e.event == "record_failed"; }),
              1);
    const fs::path record = *system.engine().record_path(info.id);
    EXPECT_LE(fs::file_size(record), 50000u);
    bool newline = false;
    const std::vector<std::string> lines = lines_of(record, newline);
    expect_whole_rows(lines, newline);
    EXPECT_GT(lines.size(), 200u);
  }
  fs::remove_all(options.records_dir);
}

TEST(MotionRecord, AMotionWhoseRecordCannotBeWrittenGoesOnSaysWhyAndTheNextIsRecordedWhole) {
  const control::EngineOptions options = engine_options("engine");
  const arm::RobotConfig config = robot();
  planner::MotionRequest request = step_from_home(config);
  const Vec3 start = request.waypoints.front();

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

// The disk of the records stalls during a motion (here the record is a pipe read only once
// the failure is said): the feeder never waits for it, the motion ends as planned, the
// failure is said once, while the motion runs, with what to check, and the record holds every
// row queued before, whole.
TEST(MotionRecord, AMotionWhoseDiskStallsEndsAsPlannedAndSaysItsRecordEndsWhereTheDiskFellBehind) {
  const control::EngineOptions options = engine_options("stall");
  const arm::RobotConfig config = robot();
  planner::MotionRequest request = step_from_home(config);
  request.velocity_m_s = 0.005;  // 14 s of motion: more rows than the queue holds
  const Vec3 start = request.waypoints.front();
  request.waypoints = {start, start + Vec3(0.06, 0.0, -0.04)};

  control::LockstepSystem system(config, options, config.home);
  const fs::path file = options.records_dir / "m-000001.csv";
  ASSERT_EQ(::mkfifo(file.c_str(), 0600), 0) << std::strerror(errno);
  const int reader = ::open(file.c_str(), O_RDONLY | O_NONBLOCK);
  ASSERT_GE(reader, 0) << std::strerror(errno);
  std::string drained;
  std::thread drain;
  std::vector<control::Event> failures;
  bool running_when_said = false;
  auto collect = [&](const control::PumpOutput& out) {
    for (const auto& e : out.events) {
      if (e.event != "record_failed") continue;
      failures.push_back(e);
      const auto now = system.engine().motion(*e.motion_id);
      running_when_said = now && now->status == control::MotionStatus::running;
      if (drain.joinable()) continue;
      drain = std::thread([&] {  // the disk comes back
        ::fcntl(reader, F_SETFL, 0);
        char buf[65536];
        for (ssize_t n; (n = ::read(reader, buf, sizeof buf)) > 0 || (n < 0 && errno == EINTR);) {
          if (n > 0) drained.append(buf, static_cast<std::size_t>(n));
        }
      });
    }
  };
  const control::MotionInfo info = system.run(request, 120.0, collect);
  if (drain.joinable()) drain.join();  // to the end of the file: the record is closed
  ::close(reader);
  EXPECT_EQ(info.status, control::MotionStatus::done) << info.message;
  ASSERT_EQ(failures.size(), 1u);
  EXPECT_TRUE(running_when_said);
  EXPECT_EQ(failures[0].message, info.record_error);
  EXPECT_NE(info.record_error.find("the disk did not keep up"), std::string::npos) << info.record_error;
  EXPECT_NE(info.record_error.find("check it"), std::string::npos) << info.record_error;
  EXPECT_EQ(info.record_error.find("Free space"), std::string::npos) << info.record_error;
  EXPECT_EQ(system.engine().record_failures(), 1u);
  ASSERT_TRUE(info.summary.has_value());  // the summary is the loop's, not the record's
  EXPECT_GT(info.summary->completion_time_s, 14.0);
  bool newline = false;
  const std::vector<std::string> lines = lines_of_text(drained, newline);
  expect_whole_rows(lines, newline);
  EXPECT_GE(lines.size() - 1, control::RecordWriter::kDefaultQueueRows - 1);
  fs::remove_all(options.records_dir);
}

// The real-time Controller's engine (finish_records_later): a motion's end waits for its
// record's last rows for kRecordInlineWait at most, under the engine's lock that every request
// needs; a disk that holds them longer is waited for by later rounds, and the motion ends once
// the disk takes them, or after kRecordWait with the record's error.
TEST(MotionRecord, AMotionsEndHoldsTheEngineBrieflyWhateverTheDiskAndEndsWhenItsRecordIsWritten) {
  const arm::RobotConfig config = robot();
  const planner::MotionRequest request = step_from_home(config);  // 800 rows: more than a pipe takes
  struct Run {
    control::MotionInfo info;
    double longest_round_ms = 0;
    double ended_after_s = 0;  // from the loop's end of the motion to the motion's end
    std::vector<std::string> lines;
    bool newline = false;
    int motion_done_events = 0;
  };
  const auto run = [&](const std::string& name, bool drain_early) {
    control::EngineOptions options = engine_options(name);
    options.finish_records_later = true;
    control::LockstepSystem system(config, options, config.home);
    const fs::path file = options.records_dir / "m-000001.csv";
    EXPECT_EQ(::mkfifo(file.c_str(), 0600), 0) << std::strerror(errno);
    const int reader = ::open(file.c_str(), O_RDONLY | O_NONBLOCK);  // open, read later
    EXPECT_GE(reader, 0) << std::strerror(errno);
    std::string drained;
    std::thread drain;
    const auto start_drain = [&] {
      drain = std::thread([&] {  // the disk comes back
        ::fcntl(reader, F_SETFL, 0);
        char buf[65536];
        for (ssize_t n; (n = ::read(reader, buf, sizeof buf)) > 0 || (n < 0 && errno == EINTR);) {
          if (n > 0) drained.append(buf, static_cast<std::size_t>(n));
        }
      });
    };
    Run r;
    system.step();
    control::PlanResult plan = system.engine().plan(request, system.engine().hold_position());
    const std::string id = system.engine().start_motion(request, std::move(plan)).id;
    std::optional<std::chrono::steady_clock::time_point> loop_done;
    bool seen_track = false;
    for (int k = 0; k < 200000 && system.engine().busy(); ++k) {
      control::PumpOutput out;
      const auto t0 = std::chrono::steady_clock::now();
      system.step(&out);
      const auto t1 = std::chrono::steady_clock::now();
      r.longest_round_ms =
          std::max(r.longest_round_ms, std::chrono::duration<double, std::milli>(t1 - t0).count());
      for (const auto& e : out.events) r.motion_done_events += e.event == "motion_done";
      // The loop has executed every sample: it holds after tracking.
      seen_track = seen_track || system.loop().mode() == rt::LoopMode::track;
      if (!loop_done && seen_track && system.loop().mode() == rt::LoopMode::hold) loop_done = t1;
      if (drain_early && loop_done && !drain.joinable() && t1 - *loop_done > std::chrono::milliseconds(200))
        start_drain();
      if (system.engine().busy()) std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    EXPECT_FALSE(system.engine().busy());
    if (loop_done)
      r.ended_after_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - *loop_done).count();
    r.info = *system.engine().motion(id);
    if (!drain.joinable()) start_drain();
    drain.join();
    ::close(reader);
    r.lines = lines_of_text(drained, r.newline);
    fs::remove_all(options.records_dir);
    return r;
  };

  // The disk takes the last rows 0.2 s after the motion's end: the motion ends then, whole.
  const Run late = run("end-late", true);
  EXPECT_EQ(late.info.status, control::MotionStatus::done) << late.info.message;
  EXPECT_EQ(late.info.record_error, "");
  EXPECT_LT(late.longest_round_ms, 200.0) << "a round waited for the disk";
  EXPECT_GT(late.ended_after_s, 0.15);
  EXPECT_LT(late.ended_after_s, 0.9);
  EXPECT_EQ(late.motion_done_events, 1);
  expect_whole_rows(late.lines, late.newline);
  EXPECT_GE(late.lines.size() - 1, late.info.summary->samples);

  // The disk takes nothing: the motion ends after about a second, saying the record may end early.
  const Run stalled = run("end-stalled", false);
  EXPECT_EQ(stalled.info.status, control::MotionStatus::done) << stalled.info.message;
  EXPECT_NE(stalled.info.record_error.find("the disk stalled"), std::string::npos)
      << stalled.info.record_error;
  EXPECT_LT(stalled.longest_round_ms, 200.0) << "a round waited for the disk";
  EXPECT_GT(stalled.ended_after_s, 0.8);
  EXPECT_EQ(stalled.motion_done_events, 1);
  expect_whole_rows(stalled.lines, stalled.newline);  // written out when the disk came back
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
  ASSERT_TRUE(history.settle(std::chrono::seconds(10)));  // the history's thread wrote it
  const auto kept = history.find(info.id);
  ASSERT_TRUE(kept.has_value());
  EXPECT_EQ(kept->status, control::MotionStatus::done);
  EXPECT_NE(kept->record_error.find("its summary could not be saved"), std::string::npos)
      << kept->record_error;
  fs::remove_all(dir);
}
