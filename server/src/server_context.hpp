#pragma once
// What every connection of the server shares.
#include <atomic>
#include <boost/asio/ssl/context.hpp>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>

#include "server_config.hpp"

namespace telerobot::server {

class Api;
class Metrics;
class StreamHub;
class LiveWatchdog;

// Open connections per remote address (limits.max_connections_per_address).
class ConnectionTracker {
 public:
  explicit ConnectionTracker(std::size_t per_address) : per_address_(per_address) {}
  bool acquire(const std::string& address) {
    std::lock_guard lock(mutex_);
    auto& n = open_[address];
    if (n >= per_address_) return false;
    ++n;
    return true;
  }
  void release(const std::string& address) {
    std::lock_guard lock(mutex_);
    auto it = open_.find(address);
    if (it != open_.end() && --it->second == 0) open_.erase(it);
  }

 private:
  std::size_t per_address_;
  std::mutex mutex_;
  std::map<std::string, std::size_t> open_;
};

struct ServerContext {
  const ServerConfig& config;
  Api& api;
  Metrics& metrics;
  StreamHub& hub;
  LiveWatchdog& watchdog;
  boost::asio::ssl::context& tls;
  ConnectionTracker connections;
  std::atomic<uint64_t> next_stream_id{1};
  std::atomic<bool> shutting_down{false};
};

}  // namespace telerobot::server
