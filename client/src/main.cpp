// telerobotctl: the remote operator (the paper's C1 and C2) for scripts and terminals.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdlib>
#include <iostream>
#include <nlohmann/json.hpp>

#include "commands.hpp"

using namespace telerobot::ctl;

namespace {
std::string env_or(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::string(v) : fallback;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"telerobotctl: drive a telerobotd server through its public API"};
  app.require_subcommand(1);
  std::string url = env_or("TELEROBOT_URL", "https://127.0.0.1:8443");
  std::string token = env_or("TELEROBOT_TOKEN", "");
  std::string ca = env_or("TELEROBOT_CA", "");
  bool quiet = false;
  app.add_option("--url", url, "server URL (env TELEROBOT_URL)")->capture_default_str();
  app.add_option("--token", token, "bearer token (env TELEROBOT_TOKEN)");
  app.add_option("--ca", ca, "CA certificate to verify the server (env TELEROBOT_CA; default: system store)");
  app.add_flag("-q,--quiet", quiet, "no progress bar");

  std::string file, id;
  bool dry_run = false;
  auto* run =
      app.add_subcommand("run", "send a motion request file, follow it to the end, print the summary");
  run->add_option("FILE", file, "motion request (JSON)")->required()->check(CLI::ExistingFile);
  run->add_flag("--dry-run", dry_run, "plan only");

  IncrementOptions inc;
  auto* increments = app.add_subcommand("increments", "cut the path into increments and stream them live");
  increments->add_option("FILE", file, "motion request (JSON) whose waypoints to follow")
      ->required()
      ->check(CLI::ExistingFile);
  increments->add_option("--increment", inc.increment_m, "increment length, m (default 0.01)");
  increments->add_option("--velocity", inc.velocity_m_s, "end-effector speed, m/s (default 0.02)");
  increments->add_option("--policy", inc.policy, "move_and_wait or blend")
      ->check(CLI::IsMember({"move_and_wait", "blend"}));
  increments
      ->add_option("--window", inc.window,
                   "blend: at most this many increments in flight (default 0: as many as the measured "
                   "round trip needs, up to the server's live queue)")
      ->check(CLI::NonNegativeNumber);

  auto* state = app.add_subcommand("state", "print the controller state");
  double lease = 30.0;
  auto* lock = app.add_subcommand("lock", "take or renew the operator lock");
  lock->add_option("--lease", lease, "lease, s")->capture_default_str();
  auto* unlock = app.add_subcommand("unlock", "release the operator lock");
  auto* stop = app.add_subcommand("stop", "controlled stop, then hold");
  auto* estop = app.add_subcommand("estop", "emergency stop");
  auto* reset = app.add_subcommand("reset", "leave estop or fault");
  double rate = 10.0, duration = 0.0;
  bool raw = false;
  auto* watch = app.add_subcommand("watch", "print telemetry and events");
  watch->add_option("--rate", rate, "samples per second")->capture_default_str();
  watch->add_option("--duration", duration, "stop after this many seconds (0: never)");
  watch->add_flag("--json", raw, "print the stream's messages as they come");
  auto* record = app.add_subcommand("record", "print a motion's record as CSV");
  record->add_option("ID", id, "motion id")->required();

  CLI11_PARSE(app, argc, argv);
  const bool progress = !quiet && isatty(STDERR_FILENO);
  try {
    HttpsClient c(ServerUrl::parse(url), token, ca);
    if (*run) return cmd_run(c, file, dry_run, progress);
    if (*increments) return cmd_increments(c, file, inc, progress);
    if (*state) return cmd_simple(c, "GET", "/api/v1/state", std::nullopt, false);
    if (*lock) return cmd_simple(c, "POST", "/api/v1/lock", nlohmann::json{{"lease_s", lease}}.dump(), false);
    if (*unlock) return cmd_simple(c, "DELETE", "/api/v1/lock", std::nullopt, false);
    if (*stop) return cmd_simple(c, "POST", "/api/v1/stop", std::string("{}"), true);
    if (*estop) return cmd_simple(c, "POST", "/api/v1/estop", std::string("{}"), false);
    if (*reset) return cmd_simple(c, "POST", "/api/v1/reset", std::string("{}"), true);
    if (*watch) return cmd_watch(c, rate, duration, raw);
    if (*record) return cmd_record(c, id);
  } catch (const CtlError& e) {
    std::cerr << "telerobotctl: " << e.what() << '\n';
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "telerobotctl: " << e.what() << '\n';
    return 1;
  }
  return 2;
}
