#pragma once
// The write side of one stream's TLS connection, without Asio's BIO pair (issue 9).
//
// Asio's ssl::stream hands every record OpenSSL writes through a BIO pair to a composed
// write on the socket: a copy out of the pair, a chain of handlers, and a completion posted
// through the scheduler, for each telemetry message of each client. Once attached, a sink is
// the SSL's write BIO: a record is sent with one non-blocking send() while SSL_write runs, so
// a stream message costs one SSL_write and one system call. What the socket does not take at
// once (the client reads slowly) is kept, in order, and sent when the socket can take it;
// `pending()` says how much, so the session stops writing telemetry until it is sent.
// Every record, Beast's own (pongs, close frames) included, goes through the sink in the
// order OpenSSL made it, so the records' sequence numbers stay in order on the wire.
//
// Telemetry records may go through a SendBatch instead (use_batch, batch_next): many streams'
// sends in one system call. The sink is then "in the batch" until the batch calls batch_sent
// from the submitting thread; records written meanwhile are kept behind it, in order, and sent
// on the strand once it is done. That handover is the only state shared with another thread
// (batch_state_, atomic).
//
// Reads are untouched: the SSL still reads from Asio's BIO pair. Used on the session's strand
// only, like the SSL object it writes for.
#include <openssl/ssl.h>

#include <atomic>
#include <boost/asio/ip/tcp.hpp>
#include <cstddef>
#include <functional>
#include <memory>
#include <string>

namespace telerobot::server {

class SendBatch;

class CipherSink {
 public:
  // `on_sent` runs on the socket's executor when kept bytes have all been sent, or with
  // `failed` true when sending them failed (the connection is lost).
  CipherSink(boost::asio::ip::tcp::socket& socket, std::size_t max_pending_bytes,
             std::function<void(bool failed)> on_sent);
  ~CipherSink();
  CipherSink(const CipherSink&) = delete;
  CipherSink& operator=(const CipherSink&) = delete;

  // Becomes `ssl`'s write BIO. Call after the handshake, with no output of Asio's unsent;
  // `owner` is kept alive while the sink waits for the socket.
  void attach(SSL* ssl, std::weak_ptr<void> owner);
  bool attached() const { return bio_ != nullptr; }
  // Bytes OpenSSL has written that are not on the socket yet.
  std::size_t pending() const { return pending_.size() - sent_; }
  // Sending failed, or more than max_pending_bytes would have been kept: every later write fails.
  bool failed() const { return failed_; }

  // Sends records written with batch_next(true) through `batch` (after attach). The socket
  // is re-registered with Asio as a possible duplicate, so that closing it removes it from
  // epoll, and the batch gets a duplicate descriptor of its own. False: not used (disabled,
  // or the descriptor could not be duplicated); the sink sends as before.
  bool use_batch(SendBatch* batch);
  // Whether the records written next (one SSL_write) may go through the batch.
  void batch_next(bool yes) { batch_next_ = yes; }
  // From the batch, on its thread: `result` is what send() gave for `bytes` (bytes sent or -errno).
  void batch_sent(int result, const std::string& bytes);

 private:
  static int bio_write(BIO* bio, const char* data, int length);
  static long bio_ctrl(BIO* bio, int cmd, long num, void* ptr);
  static int bio_create(BIO* bio);
  static int bio_destroy(BIO* bio);
  static BIO_METHOD* method();
  int write(const char* data, std::size_t length);
  void wait_writable();
  void on_writable(boost::system::error_code ec);
  void post_to_strand(std::string rest, int error);
  void after_batch(std::string rest, int error);

  boost::asio::ip::tcp::socket& socket_;
  const std::size_t max_pending_;
  std::function<void(bool)> on_sent_;
  std::weak_ptr<void> owner_;
  BIO* bio_ = nullptr;  // owned by the SSL
  std::string pending_;
  std::size_t sent_ = 0;  // of pending_
  bool waiting_ = false;
  bool failed_ = false;
  SendBatch* batch_ = nullptr;
  int batch_fd_ = -1;  // the batch's duplicate of the socket's descriptor
  bool batch_next_ = false;
  // 0: nothing in the batch; 1: a record is; 2: and records wait behind it in pending_.
  std::atomic<int> batch_state_{0};
};

}  // namespace telerobot::server
