// telerobot-bench-latency (API.md "Benchmarks"): from a request's arrival at the controller to
// the end of the control cycle that acts on it, over TLS on loopback. An increment the arm is
// waiting for (sent over the stream once the previous one is done, at a random phase of the
// loop) is timed to the cycle that executes its first sample; an estop, by POST and by stream
// message in turn, to the cycle that zeroes the servo commands. telerobotd times both with the
// loop's own clock (GET /metrics); this program makes the requests and prints the figures as
// one JSON object. Without --url it starts a telerobotd of its own (the one next to it) on the
// default configuration with a fresh data directory, and stops it at the end.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <boost/asio/post.hpp>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <thread>

#include "https_client.hpp"
#include "stream_connection.hpp"

using nlohmann::json;
using namespace telerobot::ctl;
namespace fs = std::filesystem;

namespace {

// A telerobotd of the benchmark's own, on a free port with a fresh data directory.
class OwnServer {
 public:
  OwnServer(const std::string& binary, const std::string& config, const std::string& token) {
    char tmpl[] = "/tmp/telerobot-bench-latency-XXXXXX";
    if (mkdtemp(tmpl) == nullptr) throw std::runtime_error("cannot make a temporary directory");
    dir_ = tmpl;
    int out[2];
    if (pipe(out) != 0) throw std::runtime_error("pipe failed");
    pid_ = fork();
    if (pid_ == 0) {
      dup2(out[1], STDOUT_FILENO);
      const int null = open("/dev/null", O_WRONLY);
      if (null >= 0) dup2(null, STDERR_FILENO);
      close(out[0]);
      close(out[1]);
      setenv("TELEROBOT_OPERATOR_TOKEN", token.c_str(), 1);
      setenv("TELEROBOT_OBSERVER_TOKEN", (token + "-observer").c_str(), 1);
      const std::string data = (dir_ / "data").string();
      execl(binary.c_str(), binary.c_str(), "--config", config.c_str(), "--port", "0", "--data-dir",
            data.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    close(out[1]);
    // "listening on https://..." and "ca: PATH" on stdout once it serves.
    FILE* in = fdopen(out[0], "r");
    char line[4096];
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while ((url_.empty() || ca_.empty()) && std::chrono::steady_clock::now() < deadline &&
           std::fgets(line, sizeof line, in) != nullptr) {
      std::string l(line);
      while (!l.empty() && (l.back() == '\n' || l.back() == '\r')) l.pop_back();
      if (l.rfind("listening on ", 0) == 0) url_ = l.substr(13);
      if (l.rfind("ca: ", 0) == 0) ca_ = l.substr(4);
    }
    stdout_ = in;  // kept open: the server may write more
    if (url_.empty() || ca_.empty()) {
      stop();
      throw std::runtime_error("telerobotd (" + binary + ") did not start");
    }
  }
  ~OwnServer() { stop(); }
  void stop() {
    if (pid_ > 0) {
      kill(pid_, SIGTERM);
      int status = 0;
      waitpid(pid_, &status, 0);
      pid_ = -1;
    }
    if (stdout_ != nullptr) {
      std::fclose(stdout_);
      stdout_ = nullptr;
    }
    std::error_code ec;
    if (!dir_.empty()) fs::remove_all(dir_, ec);
  }
  const std::string& url() const { return url_; }
  const std::string& ca() const { return ca_; }

 private:
  fs::path dir_;
  pid_t pid_ = -1;
  FILE* stdout_ = nullptr;
  std::string url_, ca_;
};

// `name{quantile="q"} value` lines of the Prometheus text.
double metric(const std::string& text, const std::string& name, const std::string& labels = {}) {
  const std::string key = labels.empty() ? name + " " : name + "{" + labels + "} ";
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(key, 0) == 0) return std::stod(line.substr(key.size()));
  }
  throw std::runtime_error("GET /metrics has no " + key);
}

json quantiles(const std::string& text, const std::string& name) {
  return {{"p50", metric(text, name, "quantile=\"0.5\"")},
          {"p99", metric(text, name, "quantile=\"0.99\"")},
          {"p999", metric(text, name, "quantile=\"0.999\"")},
          {"max", metric(text, name, "quantile=\"1\"")}};
}

// Waits for stream messages the main thread asks for.
struct Inbox {
  std::mutex mutex;
  std::condition_variable cv;
  uint64_t done_seq = 0;
  uint64_t estops = 0;
  std::string failure;

  template <class Pred>
  void wait(Pred pred, const char* what) {
    std::unique_lock lock(mutex);
    if (!cv.wait_for(lock, std::chrono::seconds(10), [&] { return pred() || !failure.empty(); }))
      throw std::runtime_error(std::string("timed out waiting for ") + what);
    if (!failure.empty()) throw std::runtime_error(failure);
  }
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Latency from the wire to the control loop: increments and estops over TLS on loopback."};
  std::string url, token, ca, binary, config = TELEROBOT_DEFAULT_CONFIG;
  int samples = 200;
  app.add_option("--url", url, "a running telerobotd (https://HOST:PORT); default: start one");
  app.add_option("--token", token, "operator token for --url (or TELEROBOT_TOKEN)")
      ->envname("TELEROBOT_TOKEN");
  app.add_option("--ca", ca, "CA certificate of --url");
  app.add_option("--telerobotd", binary, "telerobotd to start (default: next to this program)");
  app.add_option("--config", config, "configuration of the telerobotd started")->check(CLI::ExistingFile);
  app.add_option("--samples", samples, "increments timed; as many estops (half by POST, half by stream)")
      ->check(CLI::Range(2, 100000));
  CLI11_PARSE(app, argc, argv);

  try {
    std::unique_ptr<OwnServer> own;
    if (url.empty()) {
      if (binary.empty()) binary = (fs::canonical("/proc/self/exe").parent_path() / "telerobotd").string();
      std::random_device rd;
      token = "bench-" + std::to_string(rd()) + std::to_string(rd()) + "-operator";
      // The default configuration names its files relative to the source tree.
      fs::current_path(fs::path(config).parent_path().parent_path());
      own = std::make_unique<OwnServer>(binary, config, token);
      url = own->url();
      ca = own->ca();
    }
    HttpsClient http(ServerUrl::parse(url), token, ca);
    http.request("POST", "/api/v1/lock", std::string("{}"));
    const std::string before = http.request("GET", "/metrics").body;
    const double increments_before = metric(before, "telerobot_increment_to_cycle_samples_total");
    const double estops_before = metric(before, "telerobot_estop_to_cycle_samples_total");
    // A telerobotd from before estops were acted on between cycles (--url) has no such count.
    const bool has_between = before.find("\ntelerobot_estops_between_cycles_total ") != std::string::npos;
    const double between_before = has_between ? metric(before, "telerobot_estops_between_cycles_total") : 0.0;

    boost::asio::io_context ioc;
    StreamConnection stream(ioc, http.tls(), http.url(), token);
    Inbox inbox;
    stream.start(
        [&](const json& m) {
          std::lock_guard lock(inbox.mutex);
          const std::string type = m.value("type", "");
          if (type == "error") inbox.failure = "the server refused: " + m.dump();
          if (type == "event") {
            const std::string ev = m.value("event", "");
            if (ev == "increment_done" && m.contains("seq") && m["seq"].is_number_unsigned())
              inbox.done_seq = std::max(inbox.done_seq, m["seq"].get<uint64_t>());
            if (ev == "estop") ++inbox.estops;
            if (ev == "fault" || ev == "watchdog") inbox.failure = "the controller reported " + m.dump();
          }
          inbox.cv.notify_all();
        },
        [&](const std::string& why) {
          std::lock_guard lock(inbox.mutex);
          if (inbox.failure.empty()) inbox.failure = "the stream closed: " + why;
          inbox.cv.notify_all();
        });
    stream.send({{"type", "subscribe"}, {"rate_hz", 1}});
    stream.start_heartbeat(std::chrono::milliseconds(100));
    std::thread io([&] { ioc.run(); });
    auto send = [&](json m) { boost::asio::post(ioc, [&stream, m = std::move(m)] { stream.send(m); }); };

    std::mt19937 rng(11);
    std::uniform_int_distribution<int> pause_us(2000, 12000);  // a random phase of the loop and the pump
    const json state = json::parse(http.request("GET", "/api/v1/state").body);
    const auto x = state.at("x").get<std::vector<double>>();
    uint64_t seq = state.at("increments").at("last_seq").get<uint64_t>();
    for (int i = 0; i < samples; ++i) {
      // 1 mm down and back: the arm is at rest and waiting each time one arrives.
      const double z = x[2] - (i % 2 == 0 ? 0.001 : 0.0);
      const uint64_t s = ++seq;
      send({{"type", "increment"},
            {"seq", s},
            {"position", {x[0], x[1], z}},
            {"velocity", 0.05},
            {"policy", "move_and_wait"}});
      inbox.wait([&] { return inbox.done_seq >= s; }, "increment_done");
      std::this_thread::sleep_for(std::chrono::microseconds(60000 + pause_us(rng)));  // settled, then idle
    }
    for (int i = 0; i < samples; ++i) {
      const uint64_t seen = [&] {
        std::lock_guard lock(inbox.mutex);
        return inbox.estops;
      }();
      if (i % 2 == 0) {
        http.request("POST", "/api/v1/estop", std::string("{}"));
      } else {
        send({{"type", "estop"}});
      }
      inbox.wait([&] { return inbox.estops > seen; }, "the estop event");
      http.request("POST", "/api/v1/reset", std::string("{}"));
      // Resets count against the commands' rate limit (20 per second by default).
      std::this_thread::sleep_for(std::chrono::microseconds(60000 + pause_us(rng)));
    }
    const std::string after = http.request("GET", "/metrics").body;
    boost::asio::post(ioc, [&] { stream.close(); });
    io.join();
    try {
      http.request("DELETE", "/api/v1/lock");
    } catch (const CtlError&) {
    }

    json out;
    out["increment_to_cycle_us"] = quantiles(after, "telerobot_increment_to_cycle_microseconds");
    out["estop_to_cycle_us"] = quantiles(after, "telerobot_estop_to_cycle_microseconds");
    out["samples"] = samples;
    out["timed"] = {
        {"increment", metric(after, "telerobot_increment_to_cycle_samples_total") - increments_before},
        {"estop", metric(after, "telerobot_estop_to_cycle_samples_total") - estops_before}};
    // Estops that came while the loop slept and were acted on at once, not at its next period.
    if (has_between)
      out["estops_between_cycles"] = metric(after, "telerobot_estops_between_cycles_total") - between_before;
    out["loop"] = {{"realtime_scheduling", metric(after, "telerobot_control_realtime_scheduling") == 1.0},
                   {"wake_latency_us", quantiles(after, "telerobot_control_wake_latency_microseconds")},
                   {"deadline_misses", metric(after, "telerobot_control_deadline_misses_total")}};
    out["server"] = own ? "started by the benchmark" : url;
    // The quantiles are telerobotd's since its start: exact for a server of our own.
    if (!own) out["note"] = "quantiles since the server started, this run's and any before";
    std::cout << out.dump() << '\n';
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "telerobot-bench-latency: " << e.what() << '\n';
    return 1;
  }
}
