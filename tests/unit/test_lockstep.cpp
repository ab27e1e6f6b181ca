// Lockstep runs of the whole motion core on the simulated arm: the paper's experiments,
// determinism, stop and estop.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "telerobot/control/local_loop.hpp"
#include "telerobot/control/lockstep.hpp"
#include "telerobot/error.hpp"
#include "telerobot/planner/planners.hpp"
#include "telerobot/wire/json_io.hpp"

using telerobot::arm::Vec3;

using namespace telerobot;
namespace fs = std::filesystem;

namespace {

arm::RobotConfig robot() {
  return arm::RobotConfig::load(TELEROBOT_SOURCE_DIR "/config/robot.json");
}

planner::MotionRequest experiment(const std::string& name) {
  std::ifstream in(std::string(TELEROBOT_SOURCE_DIR "/config/experiments/") + name);
  return wire::motion_request_from_json(wire::json::parse(in), robot());
}

struct RunResult {
  control::MotionInfo info;
  std::string record;
  uint64_t underruns = 0;
};

RunResult run_motion(const planner::MotionRequest& request, double rtt_s, const std::string& dir) {
  control::EngineOptions options;
  options.records_dir = fs::temp_directory_path() / dir;
  options.motion_info_codec = wire::motion_info_codec();
  fs::remove_all(options.records_dir);
  options.operator_rtt_s = rtt_s;
  control::LockstepSystem system(robot(), options, robot().home);
  RunResult r;
  r.info = system.run(request);
  r.underruns = system.engine().underruns();
  std::ifstream in(*system.engine().record_path(r.info.id));
  std::stringstream text;
  text << in.rdbuf();
  r.record = text.str();
  fs::remove_all(options.records_dir);
  return r;
}

}  // namespace

TEST(Lockstep, PaperHighLevelExperimentMeetsThePapersFigures) {
  const RunResult r = run_motion(experiment("paper-high.json"), 0.0, "telerobot-test-high");
  ASSERT_EQ(r.info.status, control::MotionStatus::done) << r.info.message;
  const auto& s = *r.info.summary;
  EXPECT_LE(s.completion_time_s, 16.0);
  EXPECT_LE(s.max_tracking_error_m, 0.5e-3);
  EXPECT_LE(s.max_contour_error_m, 0.3e-3);
  EXPECT_LE(s.max_corner_deviation_m, 0.002);
  EXPECT_GT(s.max_corner_deviation_m, 0.0015);  // the corners really are rounded
  EXPECT_LE(s.peak_joint_acceleration_ratio, 1.0);
  EXPECT_LE(s.peak_speed_m_s, 1.005 * 0.03);
  EXPECT_GE(s.peak_speed_m_s, 0.99 * 0.03);
  EXPECT_EQ(r.underruns, 0u);  // 15 700 samples stream through a 4 096-sample FIFO without a gap
}

TEST(Lockstep, SameRequestGivesAByteIdenticalRecord) {
  const auto request = experiment("paper-high.json");
  const RunResult a = run_motion(request, 0.0, "telerobot-test-det-a");
  const RunResult b = run_motion(request, 0.0, "telerobot-test-det-b");
  EXPECT_GT(a.record.size(), 1000000u);
  EXPECT_TRUE(a.record == b.record);
}

TEST(Lockstep, RecordHasOneRowPerCycleWithContiguousCycles) {
  const RunResult r = run_motion(experiment("paper-high.json"), 0.0, "telerobot-test-rows");
  std::istringstream in(r.record);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line.rfind("cycle,t,phase,q_ref_1", 0), 0u);
  long previous = -1, rows = 0;
  while (std::getline(in, line)) {
    const long cycle = std::stol(line.substr(0, line.find(',')));
    if (previous >= 0) {
      ASSERT_EQ(cycle, previous + 1);
    }
    previous = cycle;
    ++rows;
  }
  EXPECT_GT(rows, static_cast<long>(r.info.summary->samples));
}

TEST(Lockstep, PaperLowMoveAndWaitStopsAfterEveryIncrement) {
  const RunResult r = run_motion(experiment("paper-low.json"), 0.350, "telerobot-test-low");
  ASSERT_EQ(r.info.status, control::MotionStatus::done) << r.info.message;
  const auto& s = *r.info.summary;
  EXPECT_EQ(s.increments, (std::vector<int>{14, 17, 15}));
  EXPECT_EQ(s.stops, 43);  // 46 increments: rests after all but the two corners and the end
  EXPECT_GT(s.completion_time_s, 23.8 + 45 * 0.35);
  EXPECT_LE(s.max_tracking_error_m, 0.5e-3);
}

TEST(Lockstep, PaperLowBlendKeepsMovingInsideLegs) {
  const RunResult r = run_motion(experiment("paper-low-blend.json"), 0.350, "telerobot-test-blend");
  ASSERT_EQ(r.info.status, control::MotionStatus::done) << r.info.message;
  const auto& s = *r.info.summary;
  EXPECT_EQ(s.increments, (std::vector<int>{14, 17, 15}));
  EXPECT_EQ(s.stops, 0);
  EXPECT_LE(s.completion_time_s, 24.5);
  EXPECT_LE(s.peak_joint_acceleration_ratio, 1.0);
}

TEST(Lockstep, BlendTakesAsLongAtAnyRoundTripUpToOneSecondAsWithNone) {
  // 5 mm increments at 0.03 m/s last 0.17 s: every round trip here but the first is longer
  // than one increment, which a send-on-acknowledgement operator cannot cover.
  planner::MotionRequest request = experiment("paper-low-blend.json");
  request.increment_m = 0.005;
  request.velocity_m_s = 0.03;
  const RunResult direct = run_motion(request, 0.0, "telerobot-test-bdp-0");
  ASSERT_EQ(direct.info.status, control::MotionStatus::done) << direct.info.message;
  const double reference = direct.info.summary->completion_time_s;
  for (const double rtt : {0.2, 0.5, 1.0}) {
    const RunResult r = run_motion(request, rtt, "telerobot-test-bdp");
    ASSERT_EQ(r.info.status, control::MotionStatus::done) << rtt << ": " << r.info.message;
    EXPECT_EQ(r.info.summary->stops, 0) << "round trip " << rtt << " s";
    EXPECT_LE(r.info.summary->completion_time_s, reference * 1.02) << "round trip " << rtt << " s";
  }
}

TEST(Lockstep, MoveAndWaitKeepsThePapersWaitingAtEveryRoundTrip) {
  planner::MotionRequest request = experiment("paper-low.json");
  const RunResult a = run_motion(request, 0.1, "telerobot-test-mw-1");
  const RunResult b = run_motion(request, 0.5, "telerobot-test-mw-5");
  ASSERT_EQ(b.info.status, control::MotionStatus::done) << b.info.message;
  EXPECT_EQ(a.info.summary->stops, b.info.summary->stops);
  // Each of the 45 waits after an increment lasts one more round trip.
  EXPECT_NEAR(b.info.summary->completion_time_s - a.info.summary->completion_time_s, 45 * 0.4, 0.5);
}

namespace {

struct StarvedRun {
  control::MotionInfo info;
  double max_command_step = 0.0;  // largest change of a joint's velocity command in one cycle, rad/s
  double rest_off_path_m = 0.0;   // where the arm came to rest, from the planned path
  double rest_speed = 0.0;        // joint speed at the end, rad/s
  uint64_t late_stops = 0;
};

// The paper's high-level motion, with the non-real-time side stalled mid-motion until the
// input FIFO has been empty for `starve_cycles` control cycles; the loop runs on.
StarvedRun run_starved(uint64_t starve_cycles) {
  control::EngineOptions options;
  options.records_dir = fs::temp_directory_path() / "telerobot-test-starve";
  options.motion_info_codec = wire::motion_info_codec();
  fs::remove_all(options.records_dir);
  const planner::MotionRequest request = experiment("paper-high.json");
  const arm::RobotConfig config = robot();
  const arm::Kinematics kinematics(config);
  control::LockstepSystem system(config, options,
                                 kinematics.inverse_or_throw(request.waypoints.front(), "w1"));
  system.step();
  control::PlanResult plan = system.engine().plan(request, system.engine().hold_position());
  const std::vector<Vec3> path = plan.motion.x;
  system.engine().start_motion(request, std::move(plan));
  StarvedRun out;
  rt::JointArray before = system.arm().velocity_command();
  auto watch = [&] {
    const rt::JointArray u = system.arm().velocity_command();
    for (std::size_t i = 0; i < 3; ++i)
      out.max_command_step = std::max(out.max_command_step, std::abs(u[i] - before[i]));
    before = u;
  };
  for (int c = 0; c < 4000; ++c) {  // mid-leg, at speed
    system.step();
    watch();
  }
  const std::size_t queued = system.fifos().input.read_available();
  for (uint64_t c = 0; c < queued + starve_cycles; ++c) {
    system.loop().cycle(rt::CycleTiming{});
    watch();
  }
  for (int c = 0; c < 60000 && system.engine().busy(); ++c) {
    system.step();
    watch();
  }
  for (int c = 0; c < 300; ++c) system.step();  // the arm itself settles
  out.info = system.engine().motions().back();
  out.late_stops = system.engine().late_sample_stops();
  const Vec3 rest = kinematics.forward(system.arm().true_position());
  out.rest_off_path_m = 1e9;
  for (const Vec3& p : path) out.rest_off_path_m = std::min(out.rest_off_path_m, (p - rest).norm());
  for (const double v : system.arm().true_velocity()) out.rest_speed = std::max(out.rest_speed, std::abs(v));
  fs::remove_all(options.records_dir);
  return out;
}

}  // namespace

TEST(Lockstep, ALateSampleNeverStepsTheVelocityCommand) {
  const arm::RobotConfig config = robot();
  const control::LocalLoop probe(config, config.home);
  const rt::LoopConfig loop = control::make_loop_config(config);
  // What the limits allow in one cycle: the reference may change its velocity by a T, its
  // feed-forward by the acceleration term's full swing, and the position loop corrects.
  double allowed = 0.0;
  for (std::size_t i = 0; i < 3; ++i)
    allowed = std::max(allowed, loop.max_acceleration[i] * loop.period_s * 4.0 +
                                    2.0 * loop.acceleration_feedforward_s[i] * loop.max_acceleration[i]);
  const StarvedRun normal = run_starved(0);
  ASSERT_EQ(normal.info.status, control::MotionStatus::done) << normal.info.message;
  for (const uint64_t late : {1u, 3u, loop.late_sample_hold_periods}) {
    const StarvedRun r = run_starved(late);
    SCOPED_TRACE("samples " + std::to_string(late) + " cycles late");
    EXPECT_EQ(r.info.status, control::MotionStatus::done) << r.info.message;
    EXPECT_EQ(r.late_stops, 0u);
    EXPECT_LE(r.max_command_step, allowed) << "normal run: " << normal.max_command_step;
  }
  for (const uint64_t late : {loop.late_sample_hold_periods + 1, 50u, 3000u}) {
    const StarvedRun r = run_starved(late);
    SCOPED_TRACE("samples " + std::to_string(late) + " cycles late");
    EXPECT_EQ(r.info.status, control::MotionStatus::stopped);
    EXPECT_NE(r.info.message.find("came more than"), std::string::npos) << r.info.message;
    EXPECT_EQ(r.late_stops, 1u);
    EXPECT_LE(r.max_command_step, allowed) << "normal run: " << normal.max_command_step;
    EXPECT_LE(r.rest_off_path_m, 0.5e-3) << "at rest on the path";
    EXPECT_LE(r.rest_speed, 1e-3) << "at rest";
  }
  std::printf("velocity command step per cycle: normal %.4f rad/s, allowed %.4f rad/s\n",
              normal.max_command_step, allowed);
}

TEST(Lockstep, StopDeceleratesWithinLimitsAndEndsTheMotionStopped) {
  control::EngineOptions options;
  options.records_dir = fs::temp_directory_path() / "telerobot-test-stop";
  options.motion_info_codec = wire::motion_info_codec();
  control::LockstepSystem system(robot(), options, robot().home);
  auto request = experiment("paper-high.json");
  request.velocity_m_s = 0.2;
  system.step();
  const auto info =
      system.engine().start_motion(request, system.engine().plan(request, system.engine().hold_position()));
  for (int k = 0; k < 1800; ++k) system.step();
  system.engine().stop();
  planner::Trajectory reference;
  reference.period_s = system.period_s();
  control::PumpOutput out;
  for (int k = 0; k < 2000 && system.engine().busy(); ++k) {
    system.step(&out);
    for (const auto& s : out.telemetry) reference.q.push_back(s.q_ref);
    out.telemetry.clear();
  }
  EXPECT_FALSE(system.engine().busy());
  EXPECT_EQ(system.engine().motion(info.id)->status, control::MotionStatus::stopped);
  const auto report = planner::check_limits(reference, planner::robot_limits(robot()));
  EXPECT_LE(report.peak_acceleration_ratio, 1.0 + 1e-6);
  fs::remove_all(options.records_dir);
}

TEST(Lockstep, EstopZeroesTheVelocityCommandInTheNextCycle) {
  control::EngineOptions options;
  options.records_dir = fs::temp_directory_path() / "telerobot-test-estop";
  options.motion_info_codec = wire::motion_info_codec();
  control::LockstepSystem system(robot(), options, robot().home);
  const auto request = experiment("paper-high.json");
  system.step();
  system.engine().start_motion(request, system.engine().plan(request, system.engine().hold_position()));
  for (int k = 0; k < 500; ++k) system.step();
  EXPECT_GT(system.arm().velocity_command()[1] * system.arm().velocity_command()[1] +
                system.arm().velocity_command()[2] * system.arm().velocity_command()[2],
            0.0);
  system.engine().estop();
  system.loop().cycle(rt::CycleTiming{});  // the very next period
  EXPECT_EQ(system.loop().mode(), rt::LoopMode::estop);
  for (double v : system.arm().velocity_command()) EXPECT_EQ(v, 0.0);
  EXPECT_THROW(
      system.engine().start_motion(request, system.engine().plan(request, system.engine().hold_position())),
      Error);
  system.engine().reset();
  for (int k = 0; k < 5; ++k) system.step();
  EXPECT_EQ(system.loop().mode(), rt::LoopMode::hold);
  fs::remove_all(options.records_dir);
}

namespace {
// Sends live increments the way a client does and steps until they are done.
control::MotionInfo jog(control::LockstepSystem& system, uint64_t first_seq, int count,
                        planner::Policy policy) {
  const Vec3 start = system.engine().kinematics().forward(system.engine().hold_position());
  std::string id;
  for (int i = 1; i <= count; ++i) {
    control::Increment inc;
    inc.seq = first_seq + static_cast<uint64_t>(i);
    inc.position = start + Vec3(0.0, 0.0, -0.005 * i);
    inc.velocity_m_s = 0.02;
    inc.policy = policy;
    system.engine().submit_increment(inc);
    if (id.empty()) id = *system.engine().state().motion_id;
  }
  for (int k = 0; k < 20000 && system.engine().busy(); ++k) system.step();
  EXPECT_FALSE(system.engine().busy());
  return *system.engine().motion(id);
}
}  // namespace

TEST(Lockstep, LiveIncrementsMoveTheArmAgainAfterEstopAndReset) {
  control::EngineOptions options;
  options.records_dir = fs::temp_directory_path() / "telerobot-test-live-reset";
  options.motion_info_codec = wire::motion_info_codec();
  options.live_idle_close_s = 0.2;
  control::LockstepSystem system(robot(), options, robot().home);
  system.step();
  const Vec3 before = system.engine().kinematics().forward(system.engine().hold_position());
  const auto first = jog(system, 0, 3, planner::Policy::move_and_wait);
  EXPECT_EQ(first.status, control::MotionStatus::done);
  system.engine().estop();
  for (int k = 0; k < 10; ++k) system.step();
  system.engine().reset();
  for (int k = 0; k < 10; ++k) system.step();
  const Vec3 middle = system.engine().kinematics().forward(system.engine().hold_position());
  EXPECT_NEAR((middle - before).norm(), 0.015, 1e-4);
  const auto second = jog(system, 0, 2, planner::Policy::blend);  // a new session may start its seq again
  EXPECT_EQ(second.status, control::MotionStatus::done) << second.message;
  const Vec3 after = system.engine().kinematics().forward(system.engine().hold_position());
  EXPECT_NEAR((after - middle).norm(), 0.010, 1e-4);
  ASSERT_TRUE(first.summary.has_value());
  EXPECT_EQ(first.summary->increments, (std::vector<int>{3}));
  EXPECT_NEAR(first.summary->path_length_m, 0.015, 1e-9);
  EXPECT_EQ(first.summary->stops, 2);  // at rest after increments 1 and 2 (3 is the end)
  fs::remove_all(options.records_dir);
}

TEST(Lockstep, AnIncrementAfterAnEstoppedHighLevelMotionAndResetMovesTheArm) {
  control::EngineOptions options;
  options.records_dir = fs::temp_directory_path() / "telerobot-test-high-estop-live";
  options.motion_info_codec = wire::motion_info_codec();
  options.live_idle_close_s = 0.2;
  control::LockstepSystem system(robot(), options, robot().home);
  const auto request = experiment("paper-high.json");
  system.step();
  const auto high =
      system.engine().start_motion(request, system.engine().plan(request, system.engine().hold_position()));
  for (int k = 0; k < 3000; ++k) system.step();  // well into the motion, thousands of samples queued
  system.engine().estop();
  for (int k = 0; k < 5; ++k) system.step();
  EXPECT_EQ(system.engine().motion(high.id)->status, control::MotionStatus::stopped);
  system.engine().reset();
  for (int k = 0; k < 5; ++k) system.step();
  EXPECT_EQ(system.engine().state().controller, control::ControllerState::idle);
  const Vec3 before = system.engine().kinematics().forward(system.engine().hold_position());
  const auto live = jog(system, 0, 1, planner::Policy::blend);
  EXPECT_EQ(live.status, control::MotionStatus::done) << live.message;
  const Vec3 after = system.engine().kinematics().forward(system.engine().hold_position());
  EXPECT_NEAR((after - before).norm(), 0.005, 1e-4);
  // And a planned motion is accepted again.
  EXPECT_NO_THROW(
      system.engine().start_motion(request, system.engine().plan(request, system.engine().hold_position())));
  fs::remove_all(options.records_dir);
}

TEST(Lockstep, WatchdogHaltsClientIncrementsButNotALowLevelMotionStartedByRequest) {
  control::EngineOptions options;
  options.records_dir = fs::temp_directory_path() / "telerobot-test-watchdog";
  options.motion_info_codec = wire::motion_info_codec();
  options.live_idle_close_s = 0.2;
  control::LockstepSystem system(robot(), options, robot().home);
  system.step();
  // A low-level request: the server's own operator sends the increments.
  const auto request = experiment("paper-low-blend.json");
  const auto low =
      system.engine().start_motion(request, system.engine().plan(request, system.engine().hold_position()));
  for (int k = 0; k < 3000; ++k) system.step();
  EXPECT_FALSE(system.engine().state().live_session);
  system.engine().halt_live("watchdog: test");
  for (int k = 0; k < 100; ++k) system.step();
  EXPECT_EQ(system.engine().motion(low.id)->status, control::MotionStatus::running);
  system.engine().stop();
  for (int k = 0; k < 1000 && system.engine().busy(); ++k) system.step();
  // Increments from a client: the watchdog brings them to rest.
  const Vec3 start = system.engine().kinematics().forward(system.engine().hold_position());
  for (uint64_t seq = 1; seq <= 4; ++seq) {
    control::Increment inc;
    inc.seq = seq;
    inc.position = start + Vec3(0.0, 0.0, -0.01 * static_cast<double>(seq));
    system.engine().submit_increment(inc);
  }
  for (int k = 0; k < 200; ++k) system.step();
  EXPECT_TRUE(system.engine().state().live_session);
  const auto id = *system.engine().state().motion_id;
  system.engine().halt_live("watchdog: test");
  for (int k = 0; k < 1000 && system.engine().busy(); ++k) system.step();
  EXPECT_EQ(system.engine().motion(id)->status, control::MotionStatus::stopped);
  const Vec3 rest = system.engine().kinematics().forward(system.engine().hold_position());
  EXPECT_LT((rest - start).norm(), 0.01);  // halted early, nowhere near the last increment (4 cm)
  fs::remove_all(options.records_dir);
}
