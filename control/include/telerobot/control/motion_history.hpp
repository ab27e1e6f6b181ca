#pragma once
// The motions that have ended, kept in the records directory across restarts: one CSV
// record and one summary file (<id>.json) per motion, the newest `retention` of them and no
// more than `retention_bytes` of files (the newest motion is always kept). The summary's
// text form is not this library's business: the owner passes a MotionInfoCodec
// (telerobot::wire::motion_info_codec() writes the API's JSON).
#include <cstdint>
#include <deque>
#include <filesystem>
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
  // Loads what an earlier run left (a record without a summary is listed as failed).
  MotionHistory(std::filesystem::path records_dir, std::size_t retention,
                uint64_t retention_bytes = UINT64_MAX, MotionInfoCodec codec = {});

  // Path of the record of a motion id, whether or not the motion has ended.
  std::filesystem::path record_file(const std::string& id) const { return dir_ / (id + ".csv"); }
  // The next free id, "m-000001" onwards.
  std::string next_id();

  void add(const MotionInfo& info);
  const std::deque<MotionInfo>& entries() const noexcept { return entries_; }
  uint64_t bytes() const noexcept { return bytes_; }
  std::optional<MotionInfo> find(const std::string& id) const;

 private:
  MotionInfo load_summary(const std::string& id) const;
  void apply_retention();
  uint64_t files_size(const std::string& id) const;

  std::filesystem::path dir_;
  MotionInfoCodec codec_;
  std::size_t retention_;
  uint64_t retention_bytes_;
  uint64_t next_number_ = 1;
  std::deque<MotionInfo> entries_;  // oldest first
  std::deque<uint64_t> sizes_;      // bytes of each entry's files, same order
  uint64_t bytes_ = 0;
};

}  // namespace telerobot::control
