#include "send_batch.hpp"

#include <liburing.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>

#include <atomic>
#include <boost/asio/defer.hpp>
#include <boost/asio/post.hpp>
#include <cerrno>
#include <cstring>
#include <mutex>
#include <vector>

#include "cipher_sink.hpp"
#include "metrics.hpp"

namespace telerobot::server {

namespace {
// Sends per io_uring_enter. The kernel does them all before it returns, without a point where
// it could be preempted (this kernel runs PREEMPT_NONE by default): 32 keep that under about
// 0.2 ms here, so the real-time loop's wake-up on the same CPU is not held up by a whole flush.
constexpr unsigned kRingEntries = 32;
constexpr std::size_t kSpareBuffers = 256;
}  // namespace

struct SendBatch::State {
  struct Entry {
    int fd = -1;
    std::string bytes;
    CipherSink* sink = nullptr;
    std::shared_ptr<void> owner;
    int result = 0;
  };

  boost::asio::any_io_executor executor;
  io_uring ring{};
  std::mutex mutex;
  std::vector<Entry> queued;        // under mutex
  std::vector<std::string> spare;   // under mutex: buffers to reuse
  bool posted = false;              // under mutex: a drain is posted or running (one at a time)
  int kicks_expected = 0;           // under mutex: flush_coming() without its kick() yet
  std::vector<Entry> working;       // the submitter's (one at a time: `posted`)
  std::atomic<bool> broken{false};  // io_uring failed once: every send is direct from then on
  Metrics* metrics = nullptr;

  bool ring_ready = false;

  ~State() {
    if (ring_ready) io_uring_queue_exit(&ring);
  }

  // Sends entries [begin, end) of `working` with one io_uring_enter and fills their results.
  void submit(std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      // Never null: at most kRingEntries are prepared, each time after a submit that took all
      // (one that did not leaves the batch broken, and it is not used again).
      io_uring_sqe* sqe = io_uring_get_sqe(&ring);
      Entry& e = working[i];
      io_uring_prep_send(sqe, e.fd, e.bytes.data(), e.bytes.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
      io_uring_sqe_set_data64(sqe, i);
      e.result = INT32_MIN;
    }
    const unsigned n = static_cast<unsigned>(end - begin);
    int r = 0;
    do {
      r = io_uring_submit(&ring);
    } while (r == -EINTR);
    ++metrics->ws_send_batches;
    // io_uring takes the entries in order: the first `submitted` are the kernel's.
    const unsigned submitted = r > 0 ? std::min(static_cast<unsigned>(r), n) : 0;
    unsigned reaped = 0;
    // Non-blocking sends complete while io_uring_enter runs; a short wait covers a kernel that
    // posts them a moment later.
    for (int tries = 0; reaped < submitted && tries < 3; ++tries) {
      io_uring_cqe* cqe = nullptr;
      unsigned head = 0, seen = 0;
      io_uring_for_each_cqe(&ring, head, cqe) {
        const uint64_t i = io_uring_cqe_get_data64(cqe);
        if (i >= begin && i < end) working[i].result = cqe->res;
        ++seen;
      }
      io_uring_cq_advance(&ring, seen);
      reaped += seen;
      if (reaped < submitted && tries < 2) {
        __kernel_timespec ts{0, 10'000'000};
        io_uring_wait_cqe_timeout(&ring, &cqe, &ts);
      }
    }
    if (submitted < n || reaped < submitted) {
      // Not what non-blocking sends do. A send submitted that did not complete may still be in
      // the kernel's hands: its entry (its bytes and what it holds) is kept for good and its
      // stream fails; those not submitted are sent directly; the batch is not used again.
      spdlog::error(
          "io_uring sends: submitted {} of {} ({}), {} completed; sending one system call each from now on",
          submitted, n, r < 0 ? std::strerror(-r) : "ok", reaped);
      broken.store(true);
      static auto* kept_for_good = new std::vector<Entry>;  // never freed
      for (std::size_t i = begin; i < end; ++i) {
        Entry& e = working[i];
        if (e.result != INT32_MIN) continue;
        if (i < begin + submitted) {
          kept_for_good->push_back(Entry{e.fd, std::move(e.bytes), nullptr, e.owner, 0});
          e.bytes = std::string();
          e.result = -EIO;  // its sink fails the stream
        } else {
          const ssize_t sent = ::send(e.fd, e.bytes.data(), e.bytes.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
          e.result = sent >= 0 ? static_cast<int>(sent) : -errno;
        }
      }
    }
    metrics->ws_batched_sends += n;
  }

  static void run(const std::shared_ptr<State>& self) {
    State& s = *self;
    for (;;) {
      {
        std::lock_guard lock(s.mutex);
        for (auto& e : s.working) {
          e.bytes.clear();
          // Buffers for the next flush, a TLS record each (at most 16 KB and a little).
          if (s.spare.size() < kSpareBuffers && e.bytes.capacity() <= 20 * 1024)
            s.spare.push_back(std::move(e.bytes));
        }
        s.working.clear();
        if (s.queued.empty()) {
          s.posted = false;
          return;
        }
        std::swap(s.working, s.queued);
      }
      for (std::size_t begin = 0; begin < s.working.size(); begin += kRingEntries) {
        const std::size_t end = std::min(s.working.size(), begin + kRingEntries);
        if (s.broken.load()) {
          for (std::size_t i = begin; i < end; ++i) {
            Entry& e = s.working[i];
            const ssize_t r = ::send(e.fd, e.bytes.data(), e.bytes.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
            e.result = r >= 0 ? static_cast<int>(r) : -errno;
          }
        } else {
          s.submit(begin, end);
        }
      }
      for (auto& e : s.working) {
        e.sink->batch_sent(e.result, e.bytes);
        e.owner.reset();  // the session may end here, on this thread, as on any of its own
      }
    }
  }
};

SendBatch::SendBatch(boost::asio::any_io_executor executor, bool enabled, Metrics& metrics) {
  if (!enabled) {
    reason_ = "turned off (stream.batched_sends)";
    return;
  }
  auto state = std::make_shared<State>();
  state->executor = std::move(executor);
  state->metrics = &metrics;
  const int r = io_uring_queue_init(kRingEntries, &state->ring, 0);
  if (r < 0) {
    reason_ = std::string("io_uring is not available: ") + std::strerror(-r);
    return;
  }
  state->ring_ready = true;
  state_ = std::move(state);
}

SendBatch::~SendBatch() {
  drop();
}

bool SendBatch::enabled() const noexcept {
  return state_ != nullptr && !state_->broken.load(std::memory_order_relaxed);
}

void SendBatch::add(int fd, const char* data, std::size_t length, CipherSink* sink,
                    std::shared_ptr<void> owner) {
  State& s = *state_;
  bool post = false;
  {
    std::lock_guard lock(s.mutex);
    State::Entry e;
    e.fd = fd;
    if (!s.spare.empty()) {
      e.bytes = std::move(s.spare.back());
      s.spare.pop_back();
    }
    e.bytes.assign(data, length);
    e.sink = sink;
    e.owner = std::move(owner);
    s.queued.push_back(std::move(e));
    if (!s.posted && s.kicks_expected == 0) post = s.posted = true;
  }
  if (post) boost::asio::post(s.executor, [self = state_] { State::run(self); });
}

void SendBatch::flush_coming() {
  if (!state_) return;
  std::lock_guard lock(state_->mutex);
  ++state_->kicks_expected;
}

void SendBatch::kick() {
  if (!state_) return;
  // Deferred: behind the flush's deliveries in this thread's queue (websocket_session.cpp).
  boost::asio::defer(state_->executor, [self = state_] {
    {
      std::lock_guard lock(self->mutex);
      --self->kicks_expected;
      if (self->posted) return;  // the drain that runs picks the queued sends up
      self->posted = true;
    }
    State::run(self);
  });
}

void SendBatch::drop() {
  if (!state_) return;
  std::vector<State::Entry> dropped;
  {
    std::lock_guard lock(state_->mutex);
    dropped.swap(state_->queued);
  }
}

}  // namespace telerobot::server
