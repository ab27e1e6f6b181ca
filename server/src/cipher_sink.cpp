#include "cipher_sink.hpp"

#include <fcntl.h>
#include <openssl/bio.h>
#include <sys/socket.h>
#include <unistd.h>

#include <boost/asio/error.hpp>
#include <boost/asio/post.hpp>
#include <cerrno>
#include <climits>

#include "send_batch.hpp"

namespace telerobot::server {

CipherSink::CipherSink(boost::asio::ip::tcp::socket& socket, std::size_t max_pending_bytes,
                       std::function<void(bool failed)> on_sent)
    : socket_(socket), max_pending_(max_pending_bytes), on_sent_(std::move(on_sent)) {}

CipherSink::~CipherSink() {
  // The SSL (and so the BIO) may outlive the sink by a few members: it must not write here.
  if (bio_ != nullptr) BIO_set_data(bio_, nullptr);
  if (batch_fd_ >= 0) ::close(batch_fd_);  // the batch holds the owner while it sends: nothing is in it
}

BIO_METHOD* CipherSink::method() {
  static BIO_METHOD* m = [] {
    BIO_METHOD* meth = BIO_meth_new(BIO_get_new_index() | BIO_TYPE_SOURCE_SINK, "telerobot cipher sink");
    if (meth == nullptr) return meth;
    BIO_meth_set_write(meth, &CipherSink::bio_write);
    BIO_meth_set_ctrl(meth, &CipherSink::bio_ctrl);
    BIO_meth_set_create(meth, &CipherSink::bio_create);
    BIO_meth_set_destroy(meth, &CipherSink::bio_destroy);
    return meth;
  }();
  return m;
}

int CipherSink::bio_create(BIO* bio) {
  BIO_set_init(bio, 1);
  return 1;
}

int CipherSink::bio_destroy(BIO* bio) {
  BIO_set_data(bio, nullptr);
  return 1;
}

int CipherSink::bio_write(BIO* bio, const char* data, int length) {
  BIO_clear_retry_flags(bio);
  auto* self = static_cast<CipherSink*>(BIO_get_data(bio));
  if (self == nullptr || length < 0) return -1;
  return self->write(data, static_cast<std::size_t>(length));
}

long CipherSink::bio_ctrl(BIO*, int cmd, long, void*) {
  switch (cmd) {
    case BIO_CTRL_FLUSH:  // every record is sent or kept when it is written
      return 1;
    case BIO_CTRL_WPENDING:  // nothing for OpenSSL to wait for: kept bytes are the sink's
    case BIO_CTRL_PENDING:
      return 0;
    default:  // no kTLS, no datagrams, no chains
      return 0;
  }
}

void CipherSink::attach(SSL* ssl, std::weak_ptr<void> owner) {
  if (bio_ != nullptr || ssl == nullptr) return;
  BIO_METHOD* meth = method();
  if (meth == nullptr) return;  // out of memory: Asio's own path stays in place
  BIO* bio = BIO_new(meth);
  if (bio == nullptr) return;
  BIO_set_data(bio, this);
  owner_ = std::move(owner);
  bio_ = bio;
  SSL_set0_wbio(ssl, bio);  // the SSL owns it now; the pair stays its read BIO
}

bool CipherSink::use_batch(SendBatch* batch) {
  if (batch == nullptr || !batch->enabled() || bio_ == nullptr || batch_ != nullptr) return false;
  boost::system::error_code ec;
  const auto protocol = socket_.local_endpoint(ec).protocol();
  if (ec) return false;
  // Asio leaves an accepted socket in epoll until close() removes it, which a duplicate would
  // prevent: released and assigned again, it is a "possible duplicate" that Asio removes from
  // epoll itself when it closes it. No operation has started on it yet (the handshake is done; the
  // upgrade's answer is written through the sink, after this).
  const int fd = socket_.release(ec);
  if (ec) return false;
  socket_.assign(protocol, fd, ec);
  if (ec) {
    ::close(fd);  // the session's next operation fails and it ends
    failed_ = true;
    return false;
  }
  batch_fd_ = ::fcntl(fd, F_DUPFD_CLOEXEC, 0);
  if (batch_fd_ < 0) return false;
  batch_ = batch;
  return true;
}

void CipherSink::batch_sent(int result, const std::string& bytes) {
  // On the batch's thread: only batch_state_ and posts to the strand.
  if (result >= 0 && static_cast<std::size_t>(result) == bytes.size()) {
    int expected = 1;
    if (batch_state_.compare_exchange_strong(expected, 0, std::memory_order_acq_rel)) return;
    return post_to_strand({}, 0);  // records wait behind it: the strand sends them
  }
  if (result == -EAGAIN || result == -EWOULDBLOCK || result == -EINTR) result = 0;
  if (result < 0) return post_to_strand({}, -result);
  post_to_strand(bytes.substr(static_cast<std::size_t>(result)), 0);  // the socket is full
}

void CipherSink::post_to_strand(std::string rest, int error) {
  auto keep = owner_.lock();  // alive: the batch holds it until this returns
  if (!keep) return;
  boost::asio::post(socket_.get_executor(), [this, keep = std::move(keep), rest = std::move(rest),
                                             error]() mutable { after_batch(std::move(rest), error); });
}

void CipherSink::after_batch(std::string rest, int error) {
  // What the socket did not take goes before what was kept behind it.
  if (!rest.empty()) {
    pending_.erase(0, sent_);
    pending_.insert(0, rest);
    sent_ = 0;
  }
  batch_state_.store(0, std::memory_order_release);
  if (error != 0) failed_ = true;
  if (failed_) {
    if (on_sent_) on_sent_(true);
    return;
  }
  if (!rest.empty()) return wait_writable();
  on_writable({});  // sends what was kept, or waits for the socket, then says so
}

int CipherSink::write(const char* data, std::size_t length) {
  if (failed_) return -1;
  if (length > static_cast<std::size_t>(INT_MAX)) return -1;
  if (batch_state_.load(std::memory_order_acquire) != 0) {
    // A record is in the batch: this one waits behind it.
    if (pending() + length > max_pending_) {
      failed_ = true;
      return -1;
    }
    pending_.append(data, length);
    int expected = 1;
    if (!batch_state_.compare_exchange_strong(expected, 2, std::memory_order_acq_rel) && expected == 0)
      post_to_strand({}, 0);  // the batch was done meanwhile and leaves what is kept to us
    return static_cast<int>(length);
  }
  if (batch_next_ && batch_ != nullptr && pending() == 0 && batch_->enabled()) {
    if (auto keep = owner_.lock()) {
      pending_.clear();
      sent_ = 0;
      batch_state_.store(1, std::memory_order_release);
      batch_->add(batch_fd_, data, length, this, std::move(keep));
      return static_cast<int>(length);
    }
  }
  std::size_t sent = 0;
  if (pending() == 0) {
    pending_.clear();
    sent_ = 0;
    const ssize_t n = ::send(socket_.native_handle(), data, length, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n >= 0) {
      sent = static_cast<std::size_t>(n);
    } else if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
      failed_ = true;
      return -1;
    }
  }
  if (sent < length) {
    if (pending() + (length - sent) > max_pending_) {
      // The client reads nothing, not even its pongs: the connection is given up.
      failed_ = true;
      return -1;
    }
    pending_.append(data + sent, length - sent);
    wait_writable();
  }
  return static_cast<int>(length);
}

void CipherSink::wait_writable() {
  if (waiting_) return;
  auto keep = owner_.lock();
  if (!keep) return;  // the session is being destroyed: nothing will be sent
  waiting_ = true;
  socket_.async_wait(boost::asio::socket_base::wait_write,
                     [this, keep = std::move(keep)](boost::system::error_code ec) { on_writable(ec); });
}

void CipherSink::on_writable(boost::system::error_code ec) {
  waiting_ = false;
  if (ec) failed_ = true;  // cancelled or closed: the connection is going away
  while (!failed_ && pending() > 0) {
    const ssize_t n =
        ::send(socket_.native_handle(), pending_.data() + sent_, pending(), MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) {
      sent_ += static_cast<std::size_t>(n);
    } else if (n < 0 && errno == EINTR) {
      continue;
    } else if (n == 0 || errno == EAGAIN || errno == EWOULDBLOCK) {
      return wait_writable();
    } else {
      failed_ = true;
    }
  }
  if (!failed_) {
    pending_.clear();
    sent_ = 0;
    // A large backlog's buffer is not kept for the rest of the connection.
    if (pending_.capacity() > (64u << 10)) pending_.shrink_to_fit();
  }
  if (on_sent_) on_sent_(failed_);
}

}  // namespace telerobot::server
