#include "telerobot/control/record.hpp"

#include <pthread.h>
#include <sched.h>

#include <atomic>
#include <boost/lockfree/spsc_queue.hpp>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <system_error>

#include "io_thread.hpp"
#include "telerobot/error.hpp"

namespace telerobot::control {
namespace {

struct Row {
  uint64_t cycle;
  double t_s;
  int phase;
  int mode;
  uint32_t flags;
  double q_ref[3], q[3], x_ref[3], x[3], u[3];
};

constexpr auto kWriterPeriod = std::chrono::milliseconds(10);
constexpr std::size_t kFlushRows = 100;  // 0.1 s of a 1 kHz loop
// How long the constructor waits for the file to be created, for the same reason.
constexpr auto kOpenWait = std::chrono::seconds(1);

}  // namespace

struct RecordWriter::Shared {
  Shared(std::filesystem::path record, std::size_t rows, uint64_t limit)
      : path(std::move(record)), queue(rows), capacity(rows), max_bytes(limit) {}

  std::filesystem::path path;
  boost::lockfree::spsc_queue<Row> queue;
  std::size_t capacity;
  uint64_t max_bytes;     // the file's largest size
  uint64_t bytes = 0;     // the thread's: bytes handed to the file so far, header included
  bool at_limit = false;  // the thread's: the next row did not fit, nothing more is written
  std::FILE* file = nullptr;
  long good_bytes = 0;        // the file's length at the last flush that succeeded
  std::size_t unflushed = 0;  // rows written since that flush
  bool io_failed = false;     // the thread's (the constructor's before it starts)
  // Why the record fails, said once by whoever meets it first: the thread (the file), or the
  // producer (the queue full). `said` is 1 while the text is written, 2 once it can be read.
  std::string error;
  std::atomic<int> said{0};
  bool limit_said = false;  // what was said is the size limit (written before `said` is 2)
  std::atomic<bool> flush_requested{false};
  bool dropped = false;  // the producer's: a row did not fit, nothing more is queued
  bool behind = false;   // the producer's: and that is what was said
  std::mutex mutex;      // for `closing` and the thread's sleep only
  std::condition_variable wake;
  bool closing = false;
  bool finished = false;   // the thread closed the file
  bool opened = false;     // the thread created the file and wrote its header
  int open_errno = 0;      // or failed to create it
  bool abandoned = false;  // the constructor gave up waiting for the file to be created
  pthread_t thread{};
  bool running = false;

  bool say(const std::string& why, bool limit = false) {  // true when this is what is said
    int expected = 0;
    if (!said.compare_exchange_strong(expected, 1, std::memory_order_acq_rel)) return false;
    error = why;
    limit_said = limit;
    said.store(2, std::memory_order_release);
    return true;
  }
  // The file failed: nothing more is written, and finish_file() cuts it back to the last good flush.
  void fail_io(int err) {
    io_failed = true;
    say(err != 0 ? std::strerror(err) : "write error");
  }

  void write_row(const Row& r) {
    if (io_failed || at_limit) return;
    // 20 numbers of at most 330 characters each (%.9f of DBL_MAX): the line always fits.
    char line[8192];
    const int n = std::snprintf(
        line, sizeof line,
        "%llu,%.3f,%d,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.7f,%.7f,%.7f,%.7f,%.7f,%.7f,%.6f,%.6f,%.6f,%d,%u\n",
        static_cast<unsigned long long>(r.cycle), r.t_s, r.phase, r.q_ref[0], r.q_ref[1], r.q_ref[2], r.q[0],
        r.q[1], r.q[2], r.x_ref[0], r.x_ref[1], r.x_ref[2], r.x[0], r.x[1], r.x[2], r.u[0], r.u[1], r.u[2],
        r.mode, r.flags);
    if (n < 0 || static_cast<std::size_t>(n) >= sizeof line) {
      fail_io(EOVERFLOW);
      return;
    }
    if (bytes + static_cast<uint64_t>(n) > max_bytes) {
      // The record is as large as it may be: it ends with the last whole row before this one.
      at_limit = true;
      flush_file();
      say("the record reached its size limit of " + std::to_string(max_bytes) + " bytes at cycle " +
              std::to_string(r.cycle) + ", and ends with the row before",
          true);
      return;
    }
    if (std::fwrite(line, 1, static_cast<std::size_t>(n), file) != static_cast<std::size_t>(n)) {
      fail_io(errno);
      return;
    }
    bytes += static_cast<uint64_t>(n);
  }

  void flush_file() {
    if (io_failed) return;
    if (std::fflush(file) != 0) {
      fail_io(errno);
      return;
    }
    good_bytes = std::ftell(file);
    unflushed = 0;
  }

  // The thread: every kWriterPeriod, or at once when closing, write what is queued.
  void run() {
    std::unique_lock lock(mutex);
    while (true) {
      const bool last = closing;  // after closing, nothing more is queued
      lock.unlock();
      // One by one, so a row's slot is free again as soon as it is written (consume_all frees
      // a batch's only at its end, which a stalled write would hold up).
      for (Row r; queue.pop(r);) {
        write_row(r);
        if (++unflushed >= kFlushRows) flush_file();  // a crash or a failure loses at most these
      }
      if (flush_requested.exchange(false, std::memory_order_acq_rel) || last) flush_file();
      if (last) {
        finish_file();
        lock.lock();
        finished = true;
        wake.notify_all();
        return;
      }
      lock.lock();
      wake.wait_for(lock, kWriterPeriod, [this] { return closing; });
    }
  }

  // Creates the file and writes its header, then tells the constructor: true to go on writing.
  bool open_file() {
    std::FILE* f = std::fopen(path.c_str(), "w");
    const int err = f == nullptr ? (errno != 0 ? errno : EIO) : 0;
    const auto refused = [&] {  // under `mutex`
      if (!abandoned) return false;
      // The constructor gave up and the motion was refused: leave no file it would be listed by.
      if (f != nullptr) {
        std::fclose(f);
        file = nullptr;
        std::error_code ec;
        std::filesystem::remove(path, ec);
      }
      return true;
    };
    {
      std::lock_guard lock(mutex);
      if (refused()) return false;
    }
    if (f != nullptr) {
      file = f;
      std::setvbuf(file, nullptr, _IOFBF, 1 << 16);
      if (std::fprintf(file, "%s\n", kHeader) < 0) fail_io(errno);
      bytes = std::strlen(kHeader) + 1;
      flush_file();  // the header on disk: a record that fails later keeps it
    }
    std::lock_guard lock(mutex);
    if (refused()) return false;
    opened = f != nullptr;
    open_errno = err;
    wake.notify_all();
    return f != nullptr;
  }

  void finish_file() {
    // After a failure fclose still tries to write what the buffer holds; whatever it manages
    // is cut off again below, with anything a failed write left half done.
    if (std::fclose(file) != 0 && !io_failed) fail_io(errno);
    file = nullptr;
    if (io_failed && good_bytes >= 0) {
      std::error_code ec;  // a device (a test's /dev/full) cannot be cut, and needs not be
      std::filesystem::resize_file(path, static_cast<std::uintmax_t>(good_bytes), ec);
    }
  }

  static void* entry(void* arg) {  // the thread keeps the state alive should close() stop waiting
    const std::unique_ptr<std::shared_ptr<Shared>> self(static_cast<std::shared_ptr<Shared>*>(arg));
    if ((*self)->open_file()) (*self)->run();
    return nullptr;
  }
};

RecordWriter::RecordWriter(const std::filesystem::path& file, std::size_t queue_rows, uint64_t max_bytes)
    : path_(file), shared_(std::make_shared<Shared>(file, queue_rows, max_bytes)) {
  Shared& s = *shared_;
  // The thread opens the file too: creating it on a stalled disk holds up the thread, not
  // the caller (who holds the engine's lock) for more than kOpenWait.
  auto* arg = new std::shared_ptr<Shared>(shared_);
  const int rc = start_io_thread(s.thread, &Shared::entry, arg);
  if (rc != 0) {
    delete arg;
    throw Error(ErrorKind::internal, "record_failed",
                "cannot start writing the record " + file.string() + ": " + std::strerror(rc));
  }
  std::unique_lock lock(s.mutex);
  if (!s.wake.wait_for(lock, kOpenWait, [&s] { return s.opened || s.open_errno != 0; })) {
    s.abandoned = true;  // the thread removes the file should it ever create it
    lock.unlock();
    pthread_detach(s.thread);
    throw Error(ErrorKind::unavailable, "record_failed",
                "cannot create the record " + file.string() + ": the disk did not answer within " +
                    std::to_string(std::chrono::duration_cast<std::chrono::seconds>(kOpenWait).count()) +
                    " s. Check the disk of the server's data directory, then try again");
  }
  const int err = s.open_errno;
  lock.unlock();
  if (err != 0) {
    pthread_join(s.thread, nullptr);
    throw Error(ErrorKind::internal, "record_failed",
                "cannot write the record " + file.string() + ": " + std::strerror(err));
  }
  s.running = true;
}

RecordWriter::~RecordWriter() {
  close();
}

void RecordWriter::write(const rt::Measurement& m, double t_s, RecordPhase phase, const Vec3& x_ref,
                         const Vec3& x) {
  Shared& s = *shared_;
  if (!s.running || s.dropped) return;
  Row r{};
  r.cycle = m.cycle;
  r.t_s = t_s;
  r.phase = static_cast<int>(phase);
  r.mode = static_cast<int>(m.mode);
  r.flags = m.flags;
  for (std::size_t i = 0; i < 3; ++i) {
    r.q_ref[i] = m.q_ref[i];
    r.q[i] = m.q[i];
    r.u[i] = m.u[i];
    r.x_ref[i] = x_ref[static_cast<Eigen::Index>(i)];
    r.x[i] = x[static_cast<Eigen::Index>(i)];
  }
  if (!s.queue.push(r)) {
    // The disk is stalled or too slow: the rows queued so far are written when it takes them,
    // and the record ends with them, without a gap. Said now: the thread may be stuck.
    s.dropped = true;
    s.behind = s.say("more than " + std::to_string(s.capacity) +
                     " rows waited to be written (the record ends at cycle " + std::to_string(m.cycle) +
                     "): the disk did not keep up with the control loop");
  }
}

void RecordWriter::flush() {
  shared_->flush_requested.store(true, std::memory_order_release);
}

bool RecordWriter::finish(std::chrono::milliseconds wait) {
  Shared& s = *shared_;
  if (!s.running) return true;
  bool finished;
  {
    std::unique_lock lock(s.mutex);
    if (!s.closing) {
      s.closing = true;
      s.wake.notify_all();
    }
    finished = s.finished || (wait.count() > 0 && s.wake.wait_for(lock, wait, [&s] { return s.finished; }));
  }
  if (!finished) return false;
  s.running = false;
  pthread_join(s.thread, nullptr);
  return true;
}

void RecordWriter::give_up() {
  Shared& s = *shared_;
  if (!s.running) return;
  s.running = false;
  // The disk holds the thread: it finishes the file when the disk lets it, on its own.
  pthread_detach(s.thread);
  const bool said = s.say(
      "the disk stalled: finishing the record took more than " +
      std::to_string(std::chrono::duration_cast<std::chrono::seconds>(RecordWriter::kCloseWait).count()) +
      " s; it may end early, and is written out when the disk takes it");
  s.behind = s.behind || said;
}

void RecordWriter::close() {
  if (!finish(kCloseWait)) give_up();
}

bool RecordWriter::reached_limit() const noexcept {
  return shared_->said.load(std::memory_order_acquire) == 2 && shared_->limit_said;
}

bool RecordWriter::fell_behind() const noexcept {
  return shared_->behind;
}

const std::string& RecordWriter::error() const noexcept {
  static const std::string none;
  return shared_->said.load(std::memory_order_acquire) == 2 ? shared_->error : none;
}

}  // namespace telerobot::control
