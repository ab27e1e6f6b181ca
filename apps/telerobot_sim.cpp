// telerobot-sim: one motion request through the planner, the real-time core and the
// simulated arm in deterministic lockstep; prints the motion summary as JSON.
#include <CLI/CLI.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "telerobot/control/lockstep.hpp"
#include "telerobot/error.hpp"
#include "telerobot/wire/json_io.hpp"

namespace fs = std::filesystem;
using namespace telerobot;

int main(int argc, char** argv) {
  CLI::App app{"Run one motion request in lockstep on the simulated arm and print its summary"};
  std::string request_file, csv_file, robot_file = TELEROBOT_DEFAULT_ROBOT;
  double rtt_ms = 0.0;
  std::string start = "home";
  app.add_option("request", request_file, "motion request (JSON, see API.md)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--csv", csv_file, "write the record (one row per control cycle) here");
  app.add_option("--rtt-ms", rtt_ms, "network round trip of the simulated remote operator (ms)")
      ->check(CLI::Range(0.0, 10000.0));
  app.add_option("--robot", robot_file, "robot description")->check(CLI::ExistingFile);
  app.add_option("--start", start,
                 "where the arm starts: home (then an approach move) or first (at the first waypoint)")
      ->check(CLI::IsMember({"home", "first"}));
  CLI11_PARSE(app, argc, argv);

  const fs::path scratch = fs::temp_directory_path() / ("telerobot-sim-" + std::to_string(::getpid()));
  try {
    const arm::RobotConfig robot = arm::RobotConfig::load(robot_file);
    std::ifstream in(request_file);
    const wire::json body = wire::json::parse(in);
    const planner::MotionRequest request = wire::motion_request_from_json(body, robot);
    arm::JointArray q0 = robot.home;
    if (start == "first")
      q0 = arm::Kinematics(robot).inverse_or_throw(request.waypoints.front(), "waypoint 1");

    control::EngineOptions options;
    options.records_dir = scratch;
    options.motion_info_codec = wire::motion_info_codec();
    options.operator_rtt_s = rtt_ms / 1000.0;
    control::LockstepSystem system(robot, options, q0);
    const auto began = std::chrono::steady_clock::now();
    const control::MotionInfo info = system.run(request);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - began).count();
    if (!csv_file.empty()) {
      const auto record = system.engine().record_path(info.id);
      if (record && fs::exists(*record))
        fs::copy_file(*record, csv_file, fs::copy_options::overwrite_existing);
    }
    wire::json out = info.summary ? wire::to_json(*info.summary) : wire::json::object();
    if (!info.message.empty()) out["message"] = info.message;
    const double simulated = static_cast<double>(system.loop().cycles()) * robot.control_period_s;
    out["simulated_time_s"] = simulated;
    out["wall_time_s"] = wall;
    out["realtime_factor"] = wall > 0 ? simulated / wall : 0.0;
    std::cout << out.dump(2) << std::endl;
    fs::remove_all(scratch);
    return info.status == control::MotionStatus::done ? 0 : 3;
  } catch (const Error& e) {
    std::cerr << "telerobot-sim: " << e.code() << ": " << e.what() << std::endl;
    fs::remove_all(scratch);
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "telerobot-sim: " << e.what() << std::endl;
    fs::remove_all(scratch);
    return 2;
  }
}
