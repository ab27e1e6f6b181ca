#include "cipher_sink.hpp"

#include <openssl/bio.h>
#include <sys/socket.h>

#include <boost/asio/error.hpp>
#include <cerrno>
#include <climits>

namespace telerobot::server {

CipherSink::CipherSink(boost::asio::ip::tcp::socket& socket, std::size_t max_pending_bytes,
                       std::function<void(bool failed)> on_sent)
    : socket_(socket), max_pending_(max_pending_bytes), on_sent_(std::move(on_sent)) {}

CipherSink::~CipherSink() {
  // The SSL (and so the BIO) may outlive the sink by a few members: it must not write here.
  if (bio_ != nullptr) BIO_set_data(bio_, nullptr);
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

int CipherSink::write(const char* data, std::size_t length) {
  if (failed_) return -1;
  if (length > static_cast<std::size_t>(INT_MAX)) return -1;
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
