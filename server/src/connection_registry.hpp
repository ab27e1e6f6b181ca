#pragma once
// Admission of TCP connections, decided at accept (before any TLS work): at most
// `per_address` from one remote address and `total` in all. When a cap is reached, the
// oldest connection that has not yet authenticated is evicted to make room, so that idle
// or half-open sockets can never lock a valid operator out; only when every connection
// under the cap has authenticated is the new one refused (closed at once). Thread safe.
#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace telerobot::server {

class ConnectionRegistry;

// One admitted connection. Its owner marks it authenticated once a request on it carried
// valid credentials, and gives the registry a way to close it.
class ConnectionSlot {
 public:
  ~ConnectionSlot();
  ConnectionSlot(const ConnectionSlot&) = delete;
  ConnectionSlot& operator=(const ConnectionSlot&) = delete;

  // Called at most once, from the registry's caller thread, to close the connection; it
  // must not block (post to the connection's strand).
  void set_evict(std::function<void()> evict);
  void mark_authenticated() noexcept { authenticated_.store(true, std::memory_order_relaxed); }
  bool authenticated() const noexcept { return authenticated_.load(std::memory_order_relaxed); }
  const std::string& address() const noexcept { return address_; }

 private:
  friend class ConnectionRegistry;
  ConnectionSlot(ConnectionRegistry& registry, uint64_t id, std::string address)
      : registry_(registry), id_(id), address_(std::move(address)) {}
  ConnectionRegistry& registry_;
  uint64_t id_;
  std::string address_;
  std::atomic<bool> authenticated_{false};
  // Guarded by the registry's mutex.
  std::function<void()> evict_;
  bool evicted_ = false;
};

class ConnectionRegistry {
 public:
  ConnectionRegistry(std::size_t per_address, std::size_t total) : per_address_(per_address), total_(total) {}

  // A slot for a new connection from `address`, evicting older unauthenticated connections
  // as needed; nullptr when the connection must be refused.
  std::shared_ptr<ConnectionSlot> admit(const std::string& address);
  // Out of file descriptors: lowers the cap on all connections to `total` (never raised
  // again: the descriptor limit does not grow by itself) and evicts unauthenticated
  // connections, oldest first, until the open ones fit it or none is left. Returns how many
  // it evicted.
  std::size_t shrink_total(std::size_t total);

  std::size_t open() const;
  std::size_t open_from(const std::string& address) const;
  uint64_t evicted() const noexcept { return evicted_.load(std::memory_order_relaxed); }

 private:
  friend class ConnectionSlot;
  void release(ConnectionSlot& slot);
  // Caller holds mutex_. `address` empty: any address.
  ConnectionSlot* oldest_unauthenticated(const std::string* address) const;
  void take_out(ConnectionSlot& slot, std::vector<std::function<void()>>& evictions);

  std::size_t per_address_, total_;
  mutable std::mutex mutex_;
  uint64_t next_id_ = 1;
  std::map<uint64_t, ConnectionSlot*> slots_;  // by age, oldest first
  std::map<std::string, std::size_t> per_address_open_;
  std::atomic<uint64_t> evicted_{0};
};

}  // namespace telerobot::server
