#pragma once
// The data file of a motion (the paper's NRT7): one CSV row per control cycle, written
// while the motion runs and flushed often, so a crash loses at most a fraction of a second.
//
// The rows are queued (a lock-free single-producer queue, allocated when the record is
// opened) and written by a thread of the record's own, at normal priority: the feeder that
// calls write() every cycle never waits for the disk, so a slow or stalled disk cannot starve
// the control loop of samples. A disk that falls further behind than the queue holds ends
// the record, as a full disk does.
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include "telerobot/control/types.hpp"
#include "telerobot/rt/types.hpp"

namespace telerobot::control {

enum class RecordPhase : int { approach = 0, motion = 1, settle = 2 };

class RecordWriter {
 public:
  static constexpr const char* kHeader =
      "cycle,t,phase,q_ref_1,q_ref_2,q_ref_3,q_1,q_2,q_3,x_ref,y_ref,z_ref,x,y,z,u_1,u_2,u_3,mode,flags";
  // Rows the queue holds: 8 s of a 1 kHz loop (1.2 MB).
  static constexpr std::size_t kDefaultQueueRows = 8192;
  // How long close() waits for the disk to take the last rows (a healthy one takes
  // milliseconds), and what give_up()'s error names.
  static constexpr std::chrono::milliseconds kCloseWait{1000};

  // Starts the writing thread, which opens (truncates) the file, writes the header and
  // flushes it; returns once it has. Throws Error(internal) when the file cannot be written,
  // and Error(unavailable) when the disk has not created it within 1 s (the thread then
  // removes it, should the disk create it later).
  // The file grows to `max_bytes` at most: the row that would pass it ends the record.
  explicit RecordWriter(const std::filesystem::path& file, std::size_t queue_rows = kDefaultQueueRows,
                        uint64_t max_bytes = UINT64_MAX);
  ~RecordWriter();
  RecordWriter(const RecordWriter&) = delete;
  RecordWriter& operator=(const RecordWriter&) = delete;

  // Queues a row; never blocks or makes a system call, and allocates only once, for the
  // error, should the queue be full. `t_s` is the time since the motion started.
  void write(const rt::Measurement& m, double t_s, RecordPhase phase, const Vec3& x_ref, const Vec3& x);
  // Asks for the rows queued so far to be flushed to the file (by the writing thread, within
  // about 10 ms); never blocks.
  void flush();
  // Writes what is queued, flushes, closes the file and stops the thread: returns once the
  // record is whole on disk (or has failed), or after 1 s of a stalled disk, which is then
  // the error (the thread finishes the file when the disk lets it). finish() and give_up().
  void close();
  // Asks the thread to write what is queued, flush and close the file (once), and waits up to
  // `wait` (0: not at all) for it. True once the record is whole on disk or has failed, and
  // the thread is gone; false while the disk holds it: ask again, or give_up().
  bool finish(std::chrono::milliseconds wait);
  // Stops waiting for a record that finish() has not seen finished: that is then the error
  // (the disk stalled), and the thread finishes the file when the disk lets it.
  void give_up();
  const std::filesystem::path& path() const noexcept { return path_; }
  // Why the record ends early, or empty; said as soon as it is met, and never changed:
  // - the file failed (the disk full, an I/O error: strerror's text): nothing more is
  //   written, and once closed the file holds the rows of the last flush before the failure
  //   (at most about 0.1 s earlier), whole;
  // - the queue was full, or close() gave up waiting (the disk stalled or too slow): the rows
  //   queued before are written when the disk takes them, and the record ends with them.
  // - the file reached `max_bytes`: it ends with the last whole row that fitted.
  // In every case the file never holds a row after a gap.
  const std::string& error() const noexcept;
  // The error is the second kind: the disk did not keep up. For the caller of write() only.
  bool fell_behind() const noexcept;
  // The error is the third kind: the size limit.
  bool reached_limit() const noexcept;

 private:
  struct Shared;
  std::filesystem::path path_;
  std::shared_ptr<Shared> shared_;  // the thread's too
};

}  // namespace telerobot::control
