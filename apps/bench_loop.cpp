// telerobot-bench-loop: the real-time loop in wall-clock mode on the simulated arm, driving
// the paper's high-level motion over and over, and its timing as JSON.
#include <CLI/CLI.hpp>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <thread>

#include "telerobot/control/controller.hpp"
#include "telerobot/wire/json_io.hpp"

namespace fs = std::filesystem;
using namespace telerobot;

int main(int argc, char** argv) {
  CLI::App app{"Measure the control loop's wake-up latency and compute time in wall-clock mode"};
  double seconds = 10.0;
  int priority = 80, cpu = -1;
  std::string robot_file = TELEROBOT_DEFAULT_ROBOT;
  app.add_option("--seconds", seconds, "how long to run")->check(CLI::Range(0.5, 3600.0));
  app.add_option("--priority", priority, "SCHED_FIFO priority (0: normal thread)")->check(CLI::Range(0, 99));
  app.add_option("--cpu", cpu, "pin the loop to this CPU (-1: no pinning)");
  app.add_option("--robot", robot_file, "robot description")->check(CLI::ExistingFile);
  CLI11_PARSE(app, argc, argv);

  const fs::path scratch = fs::temp_directory_path() / ("telerobot-bench-" + std::to_string(::getpid()));
  try {
    control::ControllerOptions options;
    options.robot = arm::RobotConfig::load(robot_file);
    options.data_dir = scratch;
    options.motion_info_codec = wire::motion_info_codec();
    options.rt_priority = priority;
    options.rt_cpu = cpu;
    options.record_retention = 2;
    control::Controller controller(options);
    controller.start();
    const auto request =
        wire::motion_request_from_json(wire::json::parse(R"({"mode":"high","velocity":0.05,"allowance":0.002,
          "waypoints":[[0.227,0.034,0.360],[0.318,0.067,0.255],[0.280,-0.100,0.300],[0.227,0.034,0.360]]})"),
                                       options.robot);
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    int motions = 0;
    while (std::chrono::steady_clock::now() < end) {
      if (controller.state().motion_id == std::nullopt) {
        controller.start_motion(request);
        ++motions;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    const control::LoopMetrics m = controller.metrics();
    controller.shutdown();
    wire::json out = {{"period_s", m.period_s},
                      {"cycles", m.cycles},
                      {"wake_latency_us",
                       {{"p50", m.wake_latency_us.p50},
                        {"p99", m.wake_latency_us.p99},
                        {"p999", m.wake_latency_us.p999},
                        {"max", m.wake_latency_us.max}}},
                      {"deadline_misses", m.deadline_misses},
                      {"skipped_periods", m.skipped_periods},
                      {"loop_compute_us",
                       {{"p50", m.compute_us.p50}, {"p99", m.compute_us.p99}, {"max", m.compute_us.max}}},
                      {"realtime", m.realtime_scheduling},
                      {"underruns", m.underruns},
                      {"motions_started", motions}};
    std::cout << out.dump(2) << std::endl;
    fs::remove_all(scratch);
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "telerobot-bench-loop: " << e.what() << std::endl;
    fs::remove_all(scratch);
    return 2;
  }
}
