#pragma once
// The motions that have ended, kept in the records directory across restarts: one CSV
// record and one JSON summary per motion, the newest `retention` of them and no more than
// `retention_bytes` of files (the newest motion is always kept).
#include <cstdint>
#include <deque>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "telerobot/control/types.hpp"

namespace telerobot::control {

class MotionHistory {
 public:
  // Loads what an earlier run left (a record without a summary is listed as failed).
  MotionHistory(std::filesystem::path records_dir, std::size_t retention,
                uint64_t retention_bytes = UINT64_MAX);

  // Path of the record of a motion id, whether or not the motion has ended.
  std::filesystem::path record_file(const std::string& id) const { return dir_ / (id + ".csv"); }
  // The next free id, "m-000001" onwards.
  std::string next_id();

  void add(const MotionInfo& info);
  const std::deque<MotionInfo>& entries() const noexcept { return entries_; }
  uint64_t bytes() const noexcept { return bytes_; }
  std::optional<MotionInfo> find(const std::string& id) const;

 private:
  void apply_retention();
  uint64_t files_size(const std::string& id) const;

  std::filesystem::path dir_;
  std::size_t retention_;
  uint64_t retention_bytes_;
  uint64_t next_number_ = 1;
  std::deque<MotionInfo> entries_;  // oldest first
  std::deque<uint64_t> sizes_;      // bytes of each entry's files, same order
  uint64_t bytes_ = 0;
};

}  // namespace telerobot::control
