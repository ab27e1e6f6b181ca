#pragma once
// The motions that have ended, kept in the records directory across restarts: one CSV
// record and one summary file (<id>.json) per motion, the newest `retention` of them and no
// more than `retention_bytes` of files (the newest motion is always kept). The summary's
// text form is not this library's business: the owner passes a MotionInfoCodec
// (telerobot::wire::motion_info_codec() writes the API's JSON).
//
// The list is kept in memory and answered from there. The disk is touched only by a thread
// of the history's own, at normal priority: add() never waits for it, so a motion's end (in
// the SCHED_FIFO feeder, under the engine's lock) is never held up by a slow or stalled disk,
// and neither is anything else that needs that lock. Thread safe.
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "telerobot/control/types.hpp"

namespace telerobot::control {

// How a motion's summary is written to and read from its summary file. Without one
// (the default) summaries live only in memory: nothing is written, and the records an
// earlier run left are listed as failed with a message saying their summary was not read.
struct MotionInfoCodec {
  std::string (*encode)(const MotionInfo& info) = nullptr;
  // nullopt: not a summary (the record is then listed as one the controller did not finish).
  std::optional<MotionInfo> (*decode)(const std::string& text) = nullptr;

  explicit operator bool() const noexcept { return encode != nullptr && decode != nullptr; }
};

class MotionHistory {
 public:
  // How long the destructor waits for the disk to take what is queued (a healthy one takes
  // milliseconds); past that the thread finishes on its own.
  static constexpr std::chrono::seconds kCloseWait{2};

  // Loads what an earlier run left (a record without a summary is listed as failed), and
  // applies the retention to it, before returning.
  MotionHistory(std::filesystem::path records_dir, std::size_t retention,
                uint64_t retention_bytes = UINT64_MAX, MotionInfoCodec codec = {});
  // Waits up to kCloseWait for the summaries and removals queued so far.
  ~MotionHistory();
  MotionHistory(const MotionHistory&) = delete;
  MotionHistory& operator=(const MotionHistory&) = delete;

  // Path of the record of a motion id, whether or not the motion has ended.
  std::filesystem::path record_file(const std::string& id) const { return dir_ / (id + ".csv"); }
  // The next free id, "m-000001" onwards.
  std::string next_id();

  // Lists the motion at once, and applies the retention by count at once. Its summary is
  // written, its files' size counted and the retention by bytes applied by the history's
  // thread shortly after; a summary the disk refuses is said in the listed motion's
  // record_error. Never waits for the disk.
  void add(const MotionInfo& info);
  // Oldest first.
  std::vector<MotionInfo> entries() const;
  std::optional<MotionInfo> find(const std::string& id) const;
  // Bytes of the listed motions' files, as far as the thread has counted them.
  uint64_t bytes() const;
  // Summaries and removals waiting for the disk (the one being done included), and how long
  // the oldest of them has waited: a disk that stalls shows here before anything fails.
  struct Backlog {
    std::size_t jobs = 0;
    double oldest_wait_s = 0.0;
  };
  Backlog backlog() const;
  // Waits until what was added so far is on disk and the retention applied, or `timeout`:
  // true when it is.
  bool settle(std::chrono::milliseconds timeout) const;

 private:
  struct Shared;
  std::filesystem::path dir_;
  uint64_t next_number_ = 1;
  std::shared_ptr<Shared> shared_;  // the thread's too
};

}  // namespace telerobot::control
