// telerobot-bench-plan: how long the server takes to plan a motion (what POST /api/v1/plans
// runs: MotionEngine::plan, from the arm at home), on the paper's path and on random paths
// of 10, 100 and 1000 waypoints, as JSON. The random paths are walks of random steps with a
// fixed seed, every step reachable, inside the workspace and away from the keep-out boxes of
// the robot, so that every run plans the same paths and the planner accepts all of them.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <random>

#include "telerobot/control/motion_engine.hpp"
#include "telerobot/error.hpp"
#include "telerobot/rt/rt_thread.hpp"
#include "telerobot/wire/json_io.hpp"

namespace fs = std::filesystem;
using namespace telerobot;

namespace {

struct Case {
  std::string name;
  planner::MotionRequest request;
};

// A random step from `from` is taken when every point of it, checked every `check_m`, is
// reachable (not near a singularity), needs at most half of any joint's velocity limit at the
// assigned speed, and lies at least `clearance_m` inside the workspace and away from every
// keep-out box (a rounded corner cuts inside its two legs by at most the allowance).
bool step_ok(const arm::Kinematics& kinematics, const core::SafetyZones& zones, const Vec3& from,
             const Vec3& to, double velocity_m_s, double clearance_m) {
  constexpr double check_m = 0.002;
  const int n = std::max(1, static_cast<int>(std::ceil((to - from).norm() / check_m)));
  for (int k = 0; k <= n; ++k) {
    const Vec3 p = from + (to - from) * (static_cast<double>(k) / n);
    arm::JointArray q{};
    if (kinematics.inverse_fast(p, q) != arm::IkStatus::ok) return false;
    const Vec3 qd = kinematics.jacobian(q).partialPivLu().solve((to - from).normalized() * velocity_m_s);
    for (std::size_t i = 0; i < 3; ++i) {
      if (std::abs(qd[static_cast<Eigen::Index>(i)]) > 0.5 * kinematics.config().joints[i].max_velocity)
        return false;
    }
    if (zones.enabled) {
      if (!zones.workspace.contains(p, -clearance_m)) return false;
      for (const auto& box : zones.keep_out) {
        if (box.contains(p, clearance_m)) return false;
      }
    }
  }
  return true;
}

std::vector<Vec3> random_walk(const arm::Kinematics& kinematics, const core::SafetyZones& zones,
                              const Vec3& start, std::size_t waypoints, double min_step_m, double max_step_m,
                              double velocity_m_s, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0), length(min_step_m, max_step_m);
  std::vector<Vec3> out{start};
  int failures = 0;
  while (out.size() < waypoints) {
    Vec3 dir(unit(rng), unit(rng), unit(rng));
    if (dir.norm() < 1e-3 || dir.norm() > 1.0) continue;  // uniform on the sphere
    const Vec3 next = out.back() + dir.normalized() * length(rng);
    if (step_ok(kinematics, zones, out.back(), next, velocity_m_s, 0.01)) {
      out.push_back(next);
      failures = 0;
    } else if (++failures > 100000) {
      throw std::runtime_error("no reachable random step from a waypoint; change --seed or the steps");
    }
  }
  return out;
}

// FNV-1a over the planned samples: equal fingerprints, equal plans (to the bit).
uint64_t fingerprint(const control::PlanResult& plan) {
  uint64_t h = 1469598103934665603ull;
  auto mix = [&](const void* data, std::size_t size) {
    const auto* bytes = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < size; ++i) h = (h ^ bytes[i]) * 1099511628211ull;
  };
  for (const auto* t : {&plan.approach, &plan.motion}) {
    for (const auto& q : t->q) mix(q.data(), sizeof(double) * q.size());
    for (const auto& x : t->x) mix(x.data(), sizeof(double) * 3);
  }
  return h;
}

double thread_cpu_us() {
  timespec ts{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e6 + static_cast<double>(ts.tv_nsec) * 1e-3;
}

double percentile(std::vector<double> sorted, double p) {
  std::sort(sorted.begin(), sorted.end());
  const auto rank = static_cast<std::size_t>(std::ceil(p * static_cast<double>(sorted.size())));
  return sorted[std::clamp<std::size_t>(rank, 1, sorted.size()) - 1];
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Time the planner (MotionEngine::plan, as POST /api/v1/plans) on the paper's path and random paths"};
  int iterations = 100;
  std::string robot_file = TELEROBOT_DEFAULT_ROBOT;
  std::string paper_file = TELEROBOT_PAPER_REQUEST;
  std::string mode = "high";
  uint64_t seed = 9;
  double velocity = 0.1, min_step = 0.01, max_step = 0.03;
  app.add_option("--iterations", iterations, "plans timed per case (after one untimed)")
      ->check(CLI::Range(1, 1000000));
  app.add_option("--robot", robot_file, "robot description")->check(CLI::ExistingFile);
  app.add_option("--paper", paper_file, "the paper's request")->check(CLI::ExistingFile);
  app.add_option("--mode", mode, "high (planned whole) or low (increments, end to end)")
      ->check(CLI::IsMember({"high", "low"}));
  app.add_option("--seed", seed, "seed of the random paths");
  app.add_option("--velocity", velocity, "assigned speed of the random paths (m/s)")
      ->check(CLI::Range(0.001, 0.5));
  app.add_option("--min-step", min_step, "shortest step of the random paths (m)")
      ->check(CLI::Range(0.001, 0.5));
  app.add_option("--max-step", max_step, "longest step of the random paths (m)")
      ->check(CLI::Range(0.001, 0.5));
  std::vector<std::string> only;
  app.add_option("--case", only, "run only these cases (paper, random-10, random-100, random-1000)");
  std::string memory = "daemon";
  app.add_option("--memory", memory,
                 "daemon: memory as telerobotd's loop sets it (rt::lock_process_memory: malloc keeps freed "
                 "memory, mlockall where permitted); lock-only: mlockall with glibc's malloc settings "
                 "(telerobotd before it kept freed memory); default: glibc's settings, nothing locked")
      ->check(CLI::IsMember({"daemon", "lock-only", "default"}));
  CLI11_PARSE(app, argc, argv);
  if (max_step < min_step) max_step = min_step;
  std::string memory_warning;
  if (memory != "default")
    memory_warning = rt::lock_process_memory(memory == "daemon" ? rt::RtThreadOptions{}.keep_freed_bytes : 0);

  const fs::path scratch = fs::temp_directory_path() / ("telerobot-bench-plan-" + std::to_string(::getpid()));
  try {
    const arm::RobotConfig robot = arm::RobotConfig::load(robot_file);
    const arm::Kinematics kinematics(robot);
    std::ifstream in(paper_file);
    planner::MotionRequest paper = wire::motion_request_from_json(wire::json::parse(in), robot);
    const planner::Mode planner_mode = mode == "high" ? planner::Mode::high : planner::Mode::low;
    paper.mode = planner_mode;

    std::vector<Case> cases{{"paper", paper}};
    std::mt19937_64 rng(seed);
    for (std::size_t n : {10, 100, 1000}) {
      planner::MotionRequest r = paper;
      r.velocity_m_s = velocity;
      r.waypoints = random_walk(kinematics, robot.safety, paper.waypoints.front(), n, min_step, max_step,
                                velocity, rng);
      cases.push_back({"random-" + std::to_string(n), r});
    }

    control::EngineOptions options;
    options.records_dir = scratch;
    options.motion_info_codec = wire::motion_info_codec();
    auto fifos = std::make_unique<rt::LoopFifos>();
    const control::MotionEngine engine(robot, *fifos, options, robot.home);
    const arm::JointArray from = engine.hold_position();

    wire::json out_cases = wire::json::array();
    for (const Case& c : cases) {
      if (!only.empty() && std::find(only.begin(), only.end(), c.name) == only.end()) continue;
      // Two plans before the timed ones, reported apart: the first warms the caches, the
      // second is made while the first is still held (as the running motion holds its samples
      // while the next one is planned), so that the heap has grown to what steady use needs;
      // each timed plan then reuses the memory of the one before.
      auto timed_plan = [&](double& took_us) {
        const auto began = std::chrono::steady_clock::now();
        control::PlanResult plan = engine.plan(c.request, from);
        took_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - began).count();
        return plan;
      };
      double warm_up_us[2] = {0.0, 0.0};
      const control::PlanResult first = timed_plan(warm_up_us[0]);
      timed_plan(warm_up_us[1]);
      std::vector<double> us, cpu_us;
      us.reserve(static_cast<std::size_t>(iterations));
      cpu_us.reserve(static_cast<std::size_t>(iterations));
      for (int i = 0; i < iterations; ++i) {
        const double cpu_began = thread_cpu_us();
        const auto began = std::chrono::steady_clock::now();
        const control::PlanResult plan = engine.plan(c.request, from);
        const auto ended = std::chrono::steady_clock::now();
        cpu_us.push_back(thread_cpu_us() - cpu_began);
        us.push_back(std::chrono::duration<double, std::micro>(ended - began).count());
        if (plan.motion.size() != first.motion.size())
          throw std::runtime_error("the plan changed between runs");
      }
      char print[17];
      std::snprintf(print, sizeof print, "%016llx", static_cast<unsigned long long>(fingerprint(first)));
      out_cases.push_back(
          {{"name", c.name},
           {"waypoints", c.request.waypoints.size()},
           {"velocity_m_s", c.request.velocity_m_s},
           {"path_length_m", first.path_length_m},
           {"planned_duration_s", first.planned_duration_s},
           {"samples", first.approach.size() + first.motion.size()},
           {"fingerprint", print},
           {"iterations", iterations},
           {"warm_up_us", {warm_up_us[0], warm_up_us[1]}},
           {"plan_us",
            {{"p50", percentile(us, 0.50)},
             {"p99", percentile(us, 0.99)},
             {"p999", percentile(us, 0.999)},
             {"max", *std::max_element(us.begin(), us.end())}}},
           // CPU time of the planning thread: on a shared machine, the wall
           // time less the time other processes held the core.
           {"plan_cpu_us", {{"p50", percentile(cpu_us, 0.50)}, {"p99", percentile(cpu_us, 0.99)}}}});
    }
    const wire::json out = {
        {"mode", mode},
        {"seed", seed},
        {"memory", {{"setting", memory}, {"locked", memory != "default" && memory_warning.empty()}}},
        {"cases", out_cases}};
    std::cout << out.dump(2) << std::endl;
    fs::remove_all(scratch);
    return 0;
  } catch (const Error& e) {
    std::cerr << "telerobot-bench-plan: " << e.code() << ": " << e.what() << std::endl;
    fs::remove_all(scratch);
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "telerobot-bench-plan: " << e.what() << std::endl;
    fs::remove_all(scratch);
    return 2;
  }
}
