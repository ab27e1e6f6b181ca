#pragma once
// The data file of a motion (the paper's NRT7): one CSV row per control cycle, written
// while the motion runs and flushed often, so a crash loses at most a few milliseconds.
#include <cstdio>
#include <filesystem>
#include <string>

#include "telerobot/control/types.hpp"
#include "telerobot/rt/types.hpp"

namespace telerobot::control {

enum class RecordPhase : int { approach = 0, motion = 1, settle = 2 };

class RecordWriter {
 public:
  static constexpr const char* kHeader =
      "cycle,t,phase,q_ref_1,q_ref_2,q_ref_3,q_1,q_2,q_3,x_ref,y_ref,z_ref,x,y,z,u_1,u_2,u_3,mode,flags";

  // Opens (truncates) the file and writes the header. Throws Error(internal) on failure.
  explicit RecordWriter(const std::filesystem::path& file);
  ~RecordWriter();
  RecordWriter(const RecordWriter&) = delete;
  RecordWriter& operator=(const RecordWriter&) = delete;

  // `t_s` is the time since the motion started.
  void write(const rt::Measurement& m, double t_s, RecordPhase phase, const Vec3& x_ref, const Vec3& x);
  void flush();
  void close();
  const std::filesystem::path& path() const noexcept { return path_; }
  // Why writing the file failed (the disk full, an I/O error: strerror's text), or empty.
  // From the first failed write or flush on, nothing more is written; once closed, the file
  // holds the rows of the last flush before the failure (at most 100 cycles earlier), whole,
  // and never a later row after a gap.
  const std::string& error() const noexcept { return error_; }

 private:
  void fail(int err);

  std::filesystem::path path_;
  std::FILE* file_ = nullptr;
  std::string error_;
  long good_bytes_ = 0;  // the file's length at the last flush that succeeded
};

}  // namespace telerobot::control
