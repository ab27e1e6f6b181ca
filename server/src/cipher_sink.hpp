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
// Reads are untouched: the SSL still reads from Asio's BIO pair. Used on the session's strand
// only, like the SSL object it writes for.
#include <openssl/ssl.h>

#include <boost/asio/ip/tcp.hpp>
#include <cstddef>
#include <functional>
#include <memory>
#include <string>

namespace telerobot::server {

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

 private:
  static int bio_write(BIO* bio, const char* data, int length);
  static long bio_ctrl(BIO* bio, int cmd, long num, void* ptr);
  static int bio_create(BIO* bio);
  static int bio_destroy(BIO* bio);
  static BIO_METHOD* method();
  int write(const char* data, std::size_t length);
  void wait_writable();
  void on_writable(boost::system::error_code ec);

  boost::asio::ip::tcp::socket& socket_;
  const std::size_t max_pending_;
  std::function<void(bool)> on_sent_;
  std::weak_ptr<void> owner_;
  BIO* bio_ = nullptr;  // owned by the SSL
  std::string pending_;
  std::size_t sent_ = 0;  // of pending_
  bool waiting_ = false;
  bool failed_ = false;
};

}  // namespace telerobot::server
