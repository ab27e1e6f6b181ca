#pragma once
// What every connection of the server shares.
#include <atomic>
#include <boost/asio/ssl/context.hpp>
#include <cstdint>

#include "connection_registry.hpp"
#include "server_config.hpp"

namespace telerobot::server {

class Api;
class DiskPool;
class SendBatch;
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
  DiskPool& disk;              // reads the files that requests are answered with
  SendBatch* sends = nullptr;  // streams' telemetry sends, many in one system call; null: one each
  std::atomic<uint64_t> next_stream_id{1};
  std::atomic<bool> shutting_down{false};
};

}  // namespace telerobot::server
