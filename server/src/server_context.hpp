#pragma once
// What every connection of the server shares.
#include <atomic>
#include <boost/asio/ssl/context.hpp>
#include <cstdint>

#include "connection_registry.hpp"
#include "server_config.hpp"

namespace telerobot::server {

class Api;
class Metrics;
class StreamHub;
class LiveWatchdog;

struct ServerContext {
  const ServerConfig& config;
  Api& api;
  Metrics& metrics;
  StreamHub& hub;
  LiveWatchdog& watchdog;
  boost::asio::ssl::context& tls;
  ConnectionRegistry& connections;
  std::atomic<uint64_t> next_stream_id{1};
  std::atomic<bool> shutting_down{false};
};

}  // namespace telerobot::server
