#pragma once
// telerobotctl's subcommands. Each returns the process exit status; errors throw CtlError.
#include <optional>
#include <string>

#include "https_client.hpp"

namespace telerobot::ctl {

struct IncrementOptions {
  std::optional<double> increment_m, velocity_m_s;
  std::optional<std::string> policy;  // move_and_wait | blend
  int window = 0;                     // blend: at most this many in flight (0: what the round trip needs)
};

int cmd_run(HttpsClient& c, const std::string& file, bool dry_run, bool progress);
int cmd_increments(HttpsClient& c, const std::string& file, const IncrementOptions& o, bool progress);
int cmd_watch(HttpsClient& c, double rate_hz, double duration_s, bool raw_json);
int cmd_simple(HttpsClient& c, const std::string& method, const std::string& target,
               const std::optional<std::string>& body, bool needs_lock);
int cmd_record(HttpsClient& c, const std::string& id);

}  // namespace telerobot::ctl
