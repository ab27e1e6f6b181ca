#pragma once
// The whole server minus the sockets, for the fuzz targets: the Api with its auth, lock, hub
// and watchdog against a real Controller in lockstep (no threads; the loop and the simulated
// arm run only when a request waits for them). One instance per fuzzing process; after each
// input settle() brings it back to rest so that inputs stay independent enough.
#include <boost/asio/io_context.hpp>
#include <cstdint>
#include <string>

#include "api.hpp"
#include "auth.hpp"
#include "disk_pool.hpp"
#include "live_watchdog.hpp"
#include "metrics.hpp"
#include "operator_lock.hpp"
#include "server_config.hpp"
#include "stream_hub.hpp"
#include "telerobot/control/controller.hpp"
#include "worker.hpp"

namespace telerobot::fuzz {

inline constexpr const char* kOperatorToken = "fuzz-operator-token-0123";
inline constexpr const char* kObserverToken = "fuzz-observer-token-0123";

// Crashes the fuzzer (so that libFuzzer keeps the input) when `what` is false.
void expect(bool what, const char* message, const std::string& detail = {});

class FuzzServer {
 public:
  static FuzzServer& instance();

  // Runs one request to its reply (stepping the controller while the reply waits for the
  // loop) and checks what every answer must be: a known status, JSON that parses.
  server::ApiResponse call(const server::ApiRequest& request);
  // Stops what the input started and leaves estop, retakes the operator lock.
  void settle();

  server::Api& api() { return api_; }
  control::Controller& controller() { return controller_; }
  server::StreamHub& hub() { return hub_; }

 private:
  FuzzServer();
  static server::ServerConfig make_config();
  static control::ControllerOptions make_options(const server::ServerConfig& config);

  server::ServerConfig config_;
  boost::asio::io_context ioc_;
  server::Metrics metrics_;
  server::StreamHub hub_;
  server::Auth auth_;
  server::OperatorLock lock_;
  control::Controller controller_;
  server::LiveWatchdog watchdog_;
  server::Worker worker_;
  server::DiskPool disk_;
  server::Api api_;
};

}  // namespace telerobot::fuzz
