#include "fuzz_server.hpp"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>

#include <spdlog/spdlog.h>

#include "telerobot/arm/robot_config.hpp"
#include "telerobot/wire/json_io.hpp"

namespace telerobot::fuzz {

void expect(bool what, const char* message, const std::string& detail) {
  if (what) return;
  std::fprintf(stderr, "fuzz invariant broken: %s\n%s\n", message, detail.c_str());
  std::abort();
}

namespace {
const std::filesystem::path kSource = TELEROBOT_SOURCE_DIR;

const char* tokens_set() {
  spdlog::set_level(spdlog::level::critical);  // estops and refusals are the fuzzer's daily bread
  setenv("TELEROBOT_OPERATOR_TOKEN", kOperatorToken, 1);
  setenv("TELEROBOT_OBSERVER_TOKEN", kObserverToken, 1);
  return "";
}
}  // namespace

FuzzServer& FuzzServer::instance() {
  static FuzzServer* server = new FuzzServer();  // never destroyed: libFuzzer exits at will
  return *server;
}

server::ServerConfig FuzzServer::make_config() {
  tokens_set();
  server::ServerConfig c;
  c.root = kSource;
  c.web_root = kSource / "web";
  c.robot_config = kSource / "config/robot.json";
  c.data_dir = std::filesystem::temp_directory_path() / ("telerobot-fuzz-" + std::to_string(getpid()));
  // Every input comes from one address and one identity: limits that would otherwise stop
  // all later inputs early are opened up (their own code still runs).
  c.limits.commands_per_s = 1e9;
  c.limits.command_burst = 1e9;
  c.limits.increments_per_s = 1e9;
  c.limits.increment_burst = 1e9;
  c.limits.login_failures_per_minute = 1 << 30;
  c.record_retention = 20;
  return c;
}

control::ControllerOptions FuzzServer::make_options(const server::ServerConfig& config) {
  control::ControllerOptions o;
  o.robot = arm::RobotConfig::load(config.robot_config);
  o.data_dir = config.data_dir;
  o.motion_info_codec = wire::motion_info_codec();
  o.record_retention = config.record_retention;
  o.rt_priority = 0;
  o.lockstep = true;
  return o;
}

FuzzServer::FuzzServer()
    : config_(make_config()),
      hub_(ioc_.get_executor(), 1000.0, 0.02, metrics_),
      auth_({}, config_.session_ttl_s, config_.limits.login_failures_per_minute),
      lock_(config_.default_lease_s, config_.max_lease_s),
      controller_(make_options(config_)),
      watchdog_(ioc_.get_executor(), controller_, hub_, metrics_, 0.5),
      worker_(0, 4),
      disk_(0, 4),
      api_(config_, controller_, auth_, lock_, metrics_, hub_, watchdog_, worker_, disk_) {
  api_.set_own_origins({"https://127.0.0.1:8443", "https://localhost:8443"});
  controller_.set_event_sink([this](const control::Event&) {});
  controller_.start();
  settle();
}

server::ApiResponse FuzzServer::call(const server::ApiRequest& request) {
  std::optional<server::ApiResponse> reply;
  api_.handle(request, [&](server::ApiResponse r) { reply = std::move(r); });
  for (int i = 0; i < 2000 && !reply; ++i) controller_.step(1);
  ioc_.poll();
  ioc_.restart();
  expect(reply.has_value(), "a request got no reply", request.target);
  const int s = reply->status;
  expect(s != 500, "an internal error (an exception no handler expected)", reply->body);
  expect(s == 200 || s == 201 || s == 202 || (s >= 400 && s <= 431) || s == 503, "an unexpected status",
         std::to_string(s));
  if (reply->content_type.starts_with("application/json") && reply->file.empty()) {
    const auto parsed = nlohmann::json::parse(reply->body, nullptr, false);
    expect(!parsed.is_discarded(), "an answer that is not JSON", reply->body);
    if (s >= 400) expect(parsed.contains("error"), "an error without the error object", reply->body);
  }
  return std::move(*reply);
}

void FuzzServer::settle() {
  const auto busy = [&] {
    const auto s = controller_.state();
    return s.motion_id.has_value() || s.controller == control::ControllerState::running ||
           s.controller == control::ControllerState::stopping;
  };
  if (busy()) {
    controller_.stop();
    for (int i = 0; i < 5000 && busy(); ++i) controller_.step(1);
  }
  const auto c = controller_.state().controller;
  if (c == control::ControllerState::estop || c == control::ControllerState::fault) {
    controller_.reset();
    controller_.step(3);
  }
  try {
    lock_.acquire("operator", 600.0);
  } catch (...) {
  }
  ioc_.poll();
  ioc_.restart();
}

}  // namespace telerobot::fuzz
