#pragma once
// Telemetry sends of many streams in one system call (issue 9).
//
// A flush sends one message to each of N streams: N send() calls, and on this VM a system call
// costs about a microsecond before the kernel does any TCP work (about a tenth of a message's
// whole cost). The batch gathers those sends and hands them to the kernel through io_uring, up
// to 32 in one io_uring_enter, from a handler that runs after the flush's deliveries.
// Each send is non-blocking (MSG_DONTWAIT): the kernel does it while io_uring_enter runs and
// its result (bytes sent, or -EAGAIN when the socket is full, or the error) is there when the
// call returns, as send() would have given it. Nothing waits for a socket here: what a socket
// did not take goes back to its sink, which keeps it and waits as it does for its own sends.
//
// The sink gives the batch its own duplicate of the socket's descriptor, so that a send made
// after the session closed its socket goes to the old connection, never to a new one that got
// the same number. The batch holds each sink's owner until its send is done.
//
// Without io_uring (an old kernel, a seccomp profile, io_uring_disabled) the batch is
// disabled and the sinks send one system call each, as before.
#include <boost/asio/any_io_executor.hpp>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

namespace telerobot::server {

class CipherSink;
class Metrics;

class SendBatch {
 public:
  // Submits run on `executor` (any I/O thread). `enabled` false: never used.
  SendBatch(boost::asio::any_io_executor executor, bool enabled, Metrics& metrics);
  ~SendBatch();
  SendBatch(const SendBatch&) = delete;
  SendBatch& operator=(const SendBatch&) = delete;

  bool enabled() const noexcept;
  // Why it is disabled (empty when enabled).
  const std::string& unavailable_reason() const noexcept { return reason_; }

  // Sends `length` bytes of `data` (copied) on `fd` with the next submit, then calls
  // `sink->batch_sent(result, rest)` on the submitting thread; `owner` is held until then.
  void add(int fd, const char* data, std::size_t length, CipherSink* sink, std::shared_ptr<void> owner);
  // A fan-out's sends are coming (the hub calls this before it hands a flush to its clients,
  // and kick() after): the sends it brings wait for the kick, which runs once the clients'
  // handlers are all queued ahead of it, so they go in one or two submits instead of many.
  void flush_coming();
  void kick();
  // At shutdown, with the I/O threads stopped: queued sends are dropped with what they hold.
  void drop();

  struct State;

 private:
  std::shared_ptr<State> state_;
  std::string reason_;
};

}  // namespace telerobot::server
