#include "telerobot/control/motion_history.hpp"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iterator>

namespace telerobot::control {

MotionHistory::MotionHistory(std::filesystem::path records_dir, std::size_t retention,
                             uint64_t retention_bytes, MotionInfoCodec codec)
    : dir_(std::move(records_dir)), codec_(codec), retention_(retention), retention_bytes_(retention_bytes) {
  std::filesystem::create_directories(dir_);
  std::vector<std::filesystem::path> records;
  for (const auto& entry : std::filesystem::directory_iterator(dir_)) {
    if (entry.path().extension() == ".csv") records.push_back(entry.path());
  }
  std::sort(records.begin(), records.end());
  for (const auto& record : records) {
    const std::string id = record.stem().string();
    MotionInfo info = load_summary(id);
    unsigned long long number = 0;
    if (std::sscanf(id.c_str(), "m-%llu", &number) == 1)
      next_number_ = std::max<uint64_t>(next_number_, number + 1);
    entries_.push_back(info);
    sizes_.push_back(files_size(id));
    bytes_ += sizes_.back();
  }
  apply_retention();
}

MotionInfo MotionHistory::load_summary(const std::string& id) const {
  if (codec_) {
    std::ifstream file(dir_ / (id + ".json"));
    if (file) {
      const std::string text{std::istreambuf_iterator<char>(file), std::istreambuf_iterator<char>()};
      if (auto info = codec_.decode(text)) return *info;
    }
  }
  // A motion the controller did not finish (killed mid-run), or a summary this history
  // cannot read: keep its record.
  MotionInfo info;
  info.id = id;
  info.status = MotionStatus::failed;
  info.message = codec_ ? "the controller stopped before this motion ended; its record ends there"
                        : "this motion's summary was not read (no summary codec)";
  return info;
}

uint64_t MotionHistory::files_size(const std::string& id) const {
  uint64_t total = 0;
  for (const char* ext : {".csv", ".json"}) {
    std::error_code ec;
    const auto n = std::filesystem::file_size(dir_ / (id + ext), ec);
    if (!ec) total += n;
  }
  return total;
}

std::string MotionHistory::next_id() {
  char id[32];
  std::snprintf(id, sizeof id, "m-%06llu", static_cast<unsigned long long>(next_number_++));
  return id;
}

void MotionHistory::add(const MotionInfo& info) {
  bool saved = true;
  if (codec_) {
    std::ofstream file(dir_ / (info.id + ".json"));
    file << codec_.encode(info) << '\n';
    file.close();
    saved = !file.fail();
  }
  entries_.push_back(info);
  if (!saved) {
    // Kept in memory, and said: after a restart it would be listed as unfinished.
    MotionInfo& kept = entries_.back();
    if (!kept.record_error.empty()) kept.record_error += "; ";
    kept.record_error +=
        "its summary could not be saved (the disk full?): after a restart this motion is listed "
        "as unfinished";
  }
  sizes_.push_back(files_size(info.id));
  bytes_ += sizes_.back();
  apply_retention();
}

std::optional<MotionInfo> MotionHistory::find(const std::string& id) const {
  for (const MotionInfo& info : entries_) {
    if (info.id == id) return info;
  }
  return std::nullopt;
}

void MotionHistory::apply_retention() {
  while (entries_.size() > retention_ || (entries_.size() > 1 && bytes_ > retention_bytes_)) {
    const std::string id = entries_.front().id;
    entries_.pop_front();
    bytes_ -= sizes_.front();
    sizes_.pop_front();
    std::error_code ec;
    std::filesystem::remove(dir_ / (id + ".csv"), ec);
    std::filesystem::remove(dir_ / (id + ".json"), ec);
  }
}

}  // namespace telerobot::control
