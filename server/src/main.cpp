// telerobotd: wires the controller, the API and the network together. Nothing else.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/host_name.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <thread>

#include "api.hpp"
#include "disk_pool.hpp"
#include "listener.hpp"
#include "live_watchdog.hpp"
#include "local_ca.hpp"
#include "metrics.hpp"
#include "mqtt_publisher.hpp"
#include "send_batch.hpp"
#include "server_context.hpp"
#include "stream_hub.hpp"
#include "supervision.hpp"
#include "telerobot/control/controller.hpp"
#include "telerobot/planner/time_scaling.hpp"
#include "telerobot/plant/simulated_arm.hpp"
#include "telerobot/rt/rt_thread.hpp"
#include "telerobot/wire/json_io.hpp"
#include "tls.hpp"
#include "worker.hpp"

namespace net = boost::asio;
using namespace telerobot;
using namespace telerobot::server;

namespace {

// io_context with a way to destroy its pending handlers while everything they reference
// (the connections' context, the hub, the registry) still exists; its destructor would do
// it only after those are gone.
class IoContext : public net::io_context {
 public:
  using net::io_context::io_context;
  void drop_pending() { shutdown(); }
};

struct Flags {
  std::string config = "config/telerobot.json";
  std::optional<int> port;
  std::optional<std::string> bind, cert, key, data_dir, log_level, mqtt, robot_id;
};

std::string env_or_empty(const char* name) {
  const char* v = std::getenv(name);
  return v ? v : "";
}

std::string host_for_url(const std::string& address) {
  return address.find(':') != std::string::npos ? "[" + address + "]" : address;
}

std::vector<std::string> own_origins(const std::string& bind, unsigned short port) {
  const std::string p = ":" + std::to_string(port);
  std::vector<std::string> o{"https://" + host_for_url(bind) + p};
  if (bind == "127.0.0.1" || bind == "::1" || bind == "0.0.0.0" || bind == "::" || bind == "localhost") {
    for (const char* h : {"localhost", "127.0.0.1", "[::1]"}) o.push_back(std::string("https://") + h + p);
  }
  return o;
}

int run(const Flags& flags) {
  ServerConfig config = ServerConfig::load(flags.config);
  if (flags.port) config.port = static_cast<unsigned short>(*flags.port);
  if (flags.bind) config.bind = *flags.bind;
  if (flags.cert) config.cert_file = std::filesystem::absolute(*flags.cert);
  if (flags.key) config.key_file = std::filesystem::absolute(*flags.key);
  if (flags.data_dir) config.data_dir = std::filesystem::absolute(*flags.data_dir);
  if (flags.log_level) config.log_level = *flags.log_level;
  if (flags.mqtt) config.mqtt.url = *flags.mqtt;
  if (flags.robot_id) config.mqtt.robot_id = *flags.robot_id;
  spdlog::set_level(spdlog::level::from_str(config.log_level));
  if (config.cert_file.empty() != config.key_file.empty())
    throw Error(ErrorKind::invalid, "bad_flags", "--cert and --key go together");

  const auto data_dir = config.resolve(config.data_dir);
  std::filesystem::create_directories(data_dir);

  control::ControllerOptions options;
  options.robot = arm::RobotConfig::load(config.resolve(config.robot_config));
  options.data_dir = data_dir;
  options.motion_info_codec = wire::motion_info_codec();
  options.record_retention = config.record_retention;
  options.record_retention_bytes = config.record_retention_bytes;
  options.record_max_bytes = config.record_max_bytes;
  options.max_queued_increments = config.max_queued_increments;
  options.approach_speed_m_s = config.approach_speed_m_s;
  options.watchdog_stops_high_level = config.watchdog_stops_high_level;
  options.rt_priority = config.rt_priority;
  options.rt_cpu = config.rt_cpu;
  options.rt_require = config.rt_require;
  const double control_rate_hz = 1.0 / options.robot.control_period_s;

  std::optional<LocalCertificate> local_ca;
  std::filesystem::path cert = config.resolve(config.cert_file), key = config.resolve(config.key_file);
  if (cert.empty()) {
    local_ca = ensure_local_certificate(data_dir / "tls", config.bind);
    cert = local_ca->cert;
    key = local_ca->key;
  }
  auto tls = make_server_tls_context(cert, key);

  IoContext ioc(config.io_threads);
  Metrics metrics;
  // Declared after ioc: the sessions it may still hold are dropped before it goes (below).
  SendBatch sends(ioc.get_executor(), config.stream.batched_sends, metrics);
  if (sends.enabled())
    spdlog::info("telemetry sends: through io_uring, up to 32 in one system call");
  else
    spdlog::info("telemetry sends: one system call each ({})", sends.unavailable_reason());
  StreamHub hub(ioc.get_executor(), control_rate_hz, config.stream.flush_interval_s, metrics,
                config.stream.min_rate_hz);
  hub.set_send_batch(&sends);
  Auth auth(config.resolve(config.token_file), config.session_ttl_s, config.limits.login_failures_per_minute,
            config.max_sessions);
  OperatorLock lock(config.default_lease_s, config.max_lease_s);
  lock.on_change([&hub](const LockView& v) {
    nlohmann::json ev{
        {"type", "event"},
        {"event", "lock_changed"},
        {"motion_id", nullptr},
        {"holder", v.holder ? nlohmann::json(*v.holder) : nlohmann::json(nullptr)},
        {"expires_in_s", v.expires_in_s},
        {"message", v.holder ? "the operator lock is held by " + *v.holder : "the operator lock is free"}};
    hub.broadcast(ev.dump());
  });

  control::Controller controller(options);
  controller.set_telemetry_sink([&hub](std::span<const control::TelemetrySample> s) { hub.on_samples(s); });
  controller.set_event_sink([&hub](const control::Event& e) {
    if (e.event == "record_failed") spdlog::error("motion {}: {}", e.motion_id.value_or("?"), e.message);
    hub.broadcast(wire::to_json(e).dump());
  });
  // systemd's watchdog is fed only while both the real-time loop and the non-real-time pump
  // make progress (each check is evaluated every time, so both keep their baselines).
  SystemdNotifier systemd(
      [loop = ProgressCheck([&controller] { return controller.loop_cycle(); }),
       pump = ProgressCheck([&controller] { return controller.pump_rounds(); })]() mutable {
        const bool loop_ok = loop();
        const bool pump_ok = pump();
        return loop_ok && pump_ok;
      });
  LiveWatchdog watchdog(ioc.get_executor(), controller, hub, metrics, config.watchdog_timeout_s);
  watchdog.set_controller_emits_event(true);  // halt_live() announces `watchdog` itself
  Worker plan_worker(config.limits.planner_threads, config.limits.max_queued_jobs);
  // The console's files and the records are read on threads of their own: a hung disk holds
  // those, never an I/O thread (disk_pool.hpp).
  DiskPool disk(2, 64);
  Api api(config, controller, auth, lock, metrics, hub, watchdog, plan_worker, disk);
  // A stream whose sends are batched holds a second descriptor (send_batch.hpp); without one
  // it sends unbatched.
  const std::size_t fds = raise_file_limit(2 * config.limits.max_connections + 128);
  if (fds < config.limits.max_connections + 64)
    spdlog::warn(
        "open-file limit {} is below limits.max_connections {} (+64): accept backs off when it runs out", fds,
        config.limits.max_connections);
  ConnectionRegistry connections(config.limits.max_connections_per_address, config.limits.max_connections);
  ServerContext ctx{config, api, metrics, hub, watchdog, tls, connections, disk, &sends};

  const auto endpoint = net::ip::tcp::endpoint(net::ip::make_address(config.bind), config.port);
  auto listener = std::make_shared<Listener>(ioc, endpoint, ctx);
  const unsigned short port = listener->local_endpoint().port();
  api.set_own_origins(own_origins(config.bind, port));

  // MQTT: a tap on the hub feeds the publisher's bounded queue; it publishes on its own threads.
  std::unique_ptr<MqttPublisher> mqtt;
  std::shared_ptr<StreamTap> mqtt_tap;
  if (!config.mqtt.url.empty()) {
    MqttOptions mo;
    mo.url = config.mqtt.url;
    mo.robot_id = config.mqtt.robot_id.empty() ? options.robot.name : config.mqtt.robot_id;
    mo.ca_file = config.resolve(config.mqtt.ca_file).string();
    mo.username = env_or_empty("TELEROBOT_MQTT_USERNAME");
    mo.password = env_or_empty("TELEROBOT_MQTT_PASSWORD");
    mo.keepalive_s = config.mqtt.keepalive_s;
    mo.queue_messages = config.mqtt.queue_messages;
    const bool any = config.bind == "0.0.0.0" || config.bind == "::";
    const std::string console = !config.mqtt.console_url.empty()
                                    ? config.mqtt.console_url
                                    : "https://" + (any ? net::ip::host_name() : host_for_url(config.bind)) +
                                          ":" + std::to_string(port) + "/";
    mqtt = std::make_unique<MqttPublisher>(mo, metrics, [&api] { return api.state_json(); });
    mqtt_tap = std::make_shared<StreamTap>([p = mqtt.get()](auto s) { p->on_telemetry(std::move(s)); },
                                           [p = mqtt.get()](auto m) { p->on_message(std::move(m)); });
    const double rate_hz = hub.join(mqtt_tap, config.mqtt.telemetry_rate_hz);
    mqtt->set_info(nlohmann::json{{"robot_id", mo.robot_id},
                                  {"name", options.robot.name},
                                  {"console", console},
                                  {"telemetry_rate_hz", rate_hz},
                                  {"control_period_s", options.robot.control_period_s}});
  }

  controller.start();
  if (const auto warning = controller.realtime_warning(); !warning.empty())
    spdlog::warn("control loop: {}", warning);
  unsigned ticks = 0;
  uint64_t plant_reports = 0;  // MuJoCo warnings and errors logged so far
  watchdog.start([&] {
    lock.expire();
    // Once a second: expired browser sessions end, and so do their streams; and what the
    // simulated arm's physics reported (counted on the loop, logged here, never from it).
    if (++ticks % 50 == 0) {
      for (const auto& session : auth.expire_sessions()) hub.close_session(session);
      const auto plant = telerobot::plant::mujoco_diagnostics();
      if (plant.warnings + plant.errors != plant_reports) {
        spdlog::warn("simulated arm (MuJoCo): {} warnings, {} errors so far; last: {}", plant.warnings,
                     plant.errors, plant.last_message);
        plant_reports = plant.warnings + plant.errors;
      }
    }
  });
  listener->run();
  if (mqtt) mqtt->start();

  const std::string base = "https://" + host_for_url(config.bind) + ":" + std::to_string(port);
  std::cout << "listening on " << base << std::endl;
  if (auth.generated_token())
    std::cout << "console: " << base << "/#token=" << *auth.generated_token() << std::endl;
  else
    std::cout << "console: " << base << "/ (log in with your operator token)" << std::endl;
  if (local_ca) std::cout << "ca: " << local_ca->ca_cert.string() << std::endl;
  std::fflush(stdout);
  systemd.ready("listening on " + base);
  systemd.start();

  // SIGINT/SIGTERM: bring the arm to rest (records are finished by the controller), then
  // close the streams and stop the network.
  net::signal_set signals(ioc, SIGINT, SIGTERM);
  net::steady_timer grace(ioc);
  std::thread stopper;
  signals.async_wait([&](boost::system::error_code ec, int sig) {
    if (ec) return;
    spdlog::info("signal {}: shutting down", sig);
    systemd.stopping("signal " + std::to_string(sig) + ": bringing the arm to rest");
    ctx.shutting_down = true;
    listener->stop();
    watchdog.stop();
    stopper = std::thread([&] {
      planner::stop_planning();  // a plan being computed ends within milliseconds
      plan_worker.stop();
      disk.stop(std::chrono::milliseconds(500));  // reads a hung disk holds are left behind
      controller.shutdown();
      net::post(ioc, [&] {
        hub.close_all();
        grace.expires_after(std::chrono::milliseconds(300));
        grace.async_wait([&](boost::system::error_code) { ioc.stop(); });
      });
    });
  });

  // The last catch of every I/O thread: a handler that throws is logged and the thread goes
  // on serving; the process and the control loop never end for it.
  auto serve = [&ioc] {
    for (;;) {
      try {
        ioc.run();
        return;
      } catch (const std::exception& e) {
        spdlog::error("I/O thread: {}", printable(e.what(), 200));
      } catch (...) {
        spdlog::error("I/O thread: unknown exception");
      }
    }
  };
  std::vector<std::thread> threads;
  for (int i = 1; i < config.io_threads; ++i) threads.emplace_back(serve);
  serve();
  for (auto& t : threads) t.join();
  if (stopper.joinable()) stopper.join();
  controller.shutdown();
  if (mqtt) {
    hub.leave(mqtt_tap.get());
    mqtt->stop();  // the last state and `online: false`
  }
  ioc.drop_pending();
  sends.drop();
  // Stopped already on a signal; no delivery after this.
  const std::size_t held = disk.stop(std::chrono::milliseconds(0));
  if (held > 0) {
    // Threads a hung disk still holds would wake into destructors that have run (the logger's,
    // the sessions' io_context): the process ends here without them. Records are finished and
    // closed already (controller.shutdown()); the kernel ends the process once the disk
    // answers those reads.
    spdlog::info("{} disk reads are still held by the disk: the process ends without its destructors", held);
    spdlog::info("stopped");
    spdlog::shutdown();
    std::fflush(nullptr);
    std::_Exit(0);
  }
  spdlog::info("stopped");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // Before any thread: each thread's stack is locked whole with the loop's mlockall.
  const std::string stack_warning =
      telerobot::rt::set_default_thread_stack(telerobot::rt::kDefaultThreadStack);
  spdlog::set_default_logger(spdlog::stderr_color_mt("telerobotd"));
  if (!stack_warning.empty()) spdlog::warn("threads keep glibc's default stack: {}", stack_warning);
  CLI::App app{"telerobotd: the local controller's HTTPS/WSS server"};
  Flags flags;
  app.add_option("--config", flags.config, "server configuration file")->capture_default_str();
  app.add_option("--port", flags.port, "TCP port (0: the OS chooses)")->check(CLI::Range(0, 65535));
  app.add_option("--bind", flags.bind, "address to listen on (default from the config: 127.0.0.1)");
  app.add_option("--cert", flags.cert, "TLS certificate chain (PEM); without it a local CA is made");
  app.add_option("--key", flags.key, "TLS private key (PEM)");
  app.add_option("--data-dir", flags.data_dir, "records and the generated certificate");
  app.add_option("--log-level", flags.log_level, "trace, debug, info, warn, error");
  app.add_option("--mqtt", flags.mqtt, "publish to this MQTT broker: mqtt://HOST:PORT or mqtts://HOST:PORT");
  app.add_option("--robot-id", flags.robot_id,
                 "MQTT topic level telerobot/<ID>/ (default: the robot's name)");
  CLI11_PARSE(app, argc, argv);
  try {
    return run(flags);
  } catch (const telerobot::Error& e) {
    spdlog::critical("{}", e.what());
  } catch (const std::exception& e) {
    spdlog::critical("cannot start: {}", e.what());
  }
  return 1;
}
