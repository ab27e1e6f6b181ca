#include "telerobot/control/motion_history.hpp"

#include <algorithm>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <deque>
#include <fstream>
#include <iterator>
#include <mutex>

#include "io_thread.hpp"
#include "telerobot/control/pi_mutex.hpp"
#include "telerobot/error.hpp"

namespace telerobot::control {

struct MotionHistory::Shared {
  Shared(std::filesystem::path records_dir, std::size_t keep, uint64_t keep_bytes, MotionInfoCodec c)
      : dir(std::move(records_dir)), codec(c), retention(keep), retention_bytes(keep_bytes) {}

  const std::filesystem::path dir;
  const MotionInfoCodec codec;
  const std::size_t retention;
  const uint64_t retention_bytes;

  // What follows is guarded by `mutex`, which is held for memory only, never across a file
  // operation. Priority inheritance: the SCHED_FIFO feeder takes it in add().
  mutable PiMutex mutex;
  mutable std::condition_variable_any changed;  // a job queued or done, or stopping
  std::deque<MotionInfo> entries;               // oldest first
  std::deque<uint64_t> sizes;                   // bytes of each entry's files (0 until counted)
  uint64_t bytes = 0;
  struct Job {
    std::string id;
    std::optional<MotionInfo> save;  // write its summary and count its files; else remove them
    std::chrono::steady_clock::time_point queued = std::chrono::steady_clock::now();
  };
  std::deque<Job> jobs;
  bool busy = false;                                 // the thread is doing a job
  std::chrono::steady_clock::time_point busy_since;  // queued time of the job being done
  bool stopping = false;
  bool finished = false;
  pthread_t thread{};

  uint64_t files_size(const std::string& id) const {
    uint64_t total = 0;
    for (const char* ext : {".csv", ".json"}) {
      std::error_code ec;
      const auto n = std::filesystem::file_size(dir / (id + ext), ec);
      if (!ec) total += n;
    }
    return total;
  }

  void remove_files(const std::string& id) const {
    std::error_code ec;
    std::filesystem::remove(dir / (id + ".csv"), ec);
    std::filesystem::remove(dir / (id + ".json"), ec);
  }

  bool save_summary(const MotionInfo& info) const {
    if (!codec) return true;
    std::ofstream file(dir / (info.id + ".json"));
    file << codec.encode(info) << '\n';
    file.close();
    return !file.fail();
  }

  // The oldest entries past the retention by count leave the list; their files are removed
  // by the thread (under `mutex`).
  void retain_by_count() {
    while (entries.size() > retention) {
      jobs.push_back({entries.front().id, std::nullopt});
      bytes -= sizes.front();
      entries.pop_front();
      sizes.pop_front();
    }
  }

  // The same by bytes, the newest always kept; the ids whose files are to go (under `mutex`).
  std::vector<std::string> retain_by_bytes() {
    std::vector<std::string> out;
    while (entries.size() > 1 && bytes > retention_bytes) {
      out.push_back(entries.front().id);
      bytes -= sizes.front();
      entries.pop_front();
      sizes.pop_front();
    }
    return out;
  }

  // A saved motion's files are counted (under `mutex`). It may have left the list already.
  void counted(const std::string& id, bool saved, uint64_t size) {
    for (std::size_t i = entries.size(); i-- > 0;) {
      if (entries[i].id != id) continue;
      sizes[i] = size;
      bytes += size;
      if (!saved) {
        // Kept in memory, and said: after a restart it would be listed as unfinished.
        std::string& error = entries[i].record_error;
        if (!error.empty()) error += "; ";
        error +=
            "its summary could not be saved (the disk full?): after a restart this motion is listed "
            "as unfinished";
      }
      return;
    }
  }

  void run() {
    std::unique_lock lock(mutex);
    while (true) {
      changed.wait(lock, [this] { return stopping || !jobs.empty(); });
      if (jobs.empty()) {  // stopping, and everything queued is done
        finished = true;
        changed.notify_all();
        return;
      }
      Job job = std::move(jobs.front());
      jobs.pop_front();
      busy = true;
      busy_since = job.queued;
      lock.unlock();
      std::vector<std::string> gone;
      if (job.save) {
        const bool saved = save_summary(*job.save);
        const uint64_t size = files_size(job.id);
        lock.lock();
        counted(job.id, saved, size);
        gone = retain_by_bytes();
        lock.unlock();
      } else {
        gone.push_back(job.id);
      }
      for (const std::string& id : gone) remove_files(id);
      lock.lock();
      busy = false;
      changed.notify_all();
    }
  }

  static void* entry(void* arg) {  // the thread keeps the state alive should the owner stop waiting
    const std::unique_ptr<std::shared_ptr<Shared>> self(static_cast<std::shared_ptr<Shared>*>(arg));
    (*self)->run();
    return nullptr;
  }

  MotionInfo load_summary(const std::string& id) const {
    if (codec) {
      std::ifstream file(dir / (id + ".json"));
      if (file) {
        const std::string text{std::istreambuf_iterator<char>(file), std::istreambuf_iterator<char>()};
        if (auto info = codec.decode(text)) return *info;
      }
    }
    // A motion the controller did not finish (killed mid-run), or a summary this history
    // cannot read: keep its record.
    MotionInfo info;
    info.id = id;
    info.status = MotionStatus::failed;
    info.message = codec ? "the controller stopped before this motion ended; its record ends there"
                         : "this motion's summary was not read (no summary codec)";
    return info;
  }
};

MotionHistory::MotionHistory(std::filesystem::path records_dir, std::size_t retention,
                             uint64_t retention_bytes, MotionInfoCodec codec)
    : dir_(std::move(records_dir)),
      shared_(std::make_shared<Shared>(dir_, retention, retention_bytes, codec)) {
  Shared& s = *shared_;
  // What an earlier run left, read here before anything runs: no thread needed yet.
  std::filesystem::create_directories(dir_);
  std::vector<std::filesystem::path> records;
  for (const auto& entry : std::filesystem::directory_iterator(dir_)) {
    if (entry.path().extension() == ".csv") records.push_back(entry.path());
  }
  std::sort(records.begin(), records.end());
  for (const auto& record : records) {
    const std::string id = record.stem().string();
    MotionInfo info = s.load_summary(id);
    unsigned long long number = 0;
    if (std::sscanf(id.c_str(), "m-%llu", &number) == 1)
      next_number_ = std::max<uint64_t>(next_number_, number + 1);
    s.entries.push_back(std::move(info));
    s.sizes.push_back(s.files_size(id));
    s.bytes += s.sizes.back();
  }
  s.retain_by_count();
  for (const std::string& id : s.retain_by_bytes()) s.remove_files(id);
  for (const Shared::Job& job : s.jobs) s.remove_files(job.id);
  s.jobs.clear();
  auto* arg = new std::shared_ptr<Shared>(shared_);
  if (const int rc = start_io_thread(s.thread, &Shared::entry, arg); rc != 0) {
    delete arg;
    throw Error(
        ErrorKind::internal, "history_failed",
        std::string("cannot start the thread that writes the motions' summaries: ") + std::strerror(rc));
  }
}

MotionHistory::~MotionHistory() {
  Shared& s = *shared_;
  std::unique_lock lock(s.mutex);
  s.stopping = true;
  s.changed.notify_all();
  const bool finished = s.changed.wait_for(lock, kCloseWait, [&s] { return s.finished; });
  lock.unlock();
  if (finished) {
    pthread_join(s.thread, nullptr);
  } else {
    pthread_detach(s.thread);  // the disk holds it: it finishes when the disk lets it
  }
}

std::string MotionHistory::next_id() {
  char id[32];
  std::snprintf(id, sizeof id, "m-%06llu", static_cast<unsigned long long>(next_number_++));
  return id;
}

void MotionHistory::add(const MotionInfo& info) {
  Shared& s = *shared_;
  {
    std::lock_guard lock(s.mutex);
    s.entries.push_back(info);
    s.sizes.push_back(0);
    s.jobs.push_back({info.id, info});
    s.retain_by_count();
  }
  s.changed.notify_all();
}

std::vector<MotionInfo> MotionHistory::entries() const {
  std::lock_guard lock(shared_->mutex);
  return {shared_->entries.begin(), shared_->entries.end()};
}

std::optional<MotionInfo> MotionHistory::find(const std::string& id) const {
  std::lock_guard lock(shared_->mutex);
  for (const MotionInfo& info : shared_->entries) {
    if (info.id == id) return info;
  }
  return std::nullopt;
}

uint64_t MotionHistory::bytes() const {
  std::lock_guard lock(shared_->mutex);
  return shared_->bytes;
}

MotionHistory::Backlog MotionHistory::backlog() const {
  const Shared& s = *shared_;
  std::lock_guard lock(s.mutex);
  Backlog b;
  b.jobs = s.jobs.size() + (s.busy ? 1 : 0);
  if (b.jobs > 0) {
    const auto oldest = s.busy ? s.busy_since : s.jobs.front().queued;
    b.oldest_wait_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - oldest).count();
  }
  return b;
}

bool MotionHistory::settle(std::chrono::milliseconds timeout) const {
  Shared& s = *shared_;
  std::unique_lock lock(s.mutex);
  return s.changed.wait_for(lock, timeout, [&s] { return s.jobs.empty() && !s.busy; });
}

}  // namespace telerobot::control
