// Cartesian safety zones (config/robot.json "safety"): the planner refuses a path that
// leaves the workspace or enters a keep-out box, naming the waypoint or leg; live increments
// that would cross are refused; the loop stops the arm and faults when the measured point
// strays by more than the margin; an arm outside may move back in.
#include <gtest/gtest.h>

#include <filesystem>

#include "telerobot/control/lockstep.hpp"
#include "telerobot/error.hpp"
#include "telerobot/wire/json_io.hpp"

using namespace telerobot;
namespace fs = std::filesystem;
using arm::Vec3;

namespace {

// A fixture box on the straight line from kA to kB; the workspace floor at z = 0.2.
const Vec3 kA{0.22, 0.0, 0.30}, kB{0.34, 0.0, 0.30};

arm::RobotConfig zoned_robot() {
  arm::RobotConfig r = arm::RobotConfig::load(TELEROBOT_SOURCE_DIR "/config/robot.json");
  r.safety.enabled = true;
  r.safety.workspace = {"workspace", Vec3(-0.6, -0.6, 0.2), Vec3(0.6, 0.6, 0.8)};
  r.safety.keep_out = {{"fixture", Vec3(0.27, -0.03, 0.28), Vec3(0.29, 0.03, 0.32)}};
  r.safety.margin_m = 0.005;
  return r;
}

planner::MotionRequest high(std::vector<Vec3> waypoints) {
  planner::MotionRequest r;
  r.mode = planner::Mode::high;
  r.waypoints = std::move(waypoints);
  r.velocity_m_s = 0.05;
  return r;
}

class SafetyZones : public ::testing::Test {
 protected:
  void SetUp() override {
    options_.records_dir = fs::temp_directory_path() / ("telerobot-test-zones-" + std::to_string(::getpid()));
    options_.motion_info_codec = wire::motion_info_codec();
    fs::remove_all(options_.records_dir);
  }
  void TearDown() override { fs::remove_all(options_.records_dir); }
  std::string refusal(control::LockstepSystem& system, const planner::MotionRequest& request) {
    try {
      system.engine().plan(request, system.engine().hold_position());
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), "safety_zone") << e.what();
      EXPECT_EQ(e.kind(), ErrorKind::unprocessable);
      return e.what();
    }
    return "";
  }
  control::EngineOptions options_;
};

}  // namespace

TEST(SafetyZonesCheck, AllowsSaysWhatViolationSaysAroundEveryBoundary) {
  const core::SafetyZones zones = zoned_robot().safety;
  // Points on a grid that straddles the workspace's and the fixture's faces, with and
  // without the loop's slack.
  int allowed = 0, refused = 0;
  for (double x = 0.25; x <= 0.31; x += 0.0025) {
    for (double y = -0.05; y <= 0.05; y += 0.0025) {
      for (double z = 0.18; z <= 0.34; z += 0.0025) {
        for (double slack : {0.0, 0.005}) {
          const Vec3 p(x, y, z);
          const bool allows = zones.allows(p, slack);
          EXPECT_EQ(allows, zones.violation(p, slack).empty()) << p.transpose() << " slack " << slack;
          (allows ? allowed : refused)++;
        }
      }
    }
  }
  EXPECT_GT(allowed, 1000);
  EXPECT_GT(refused, 1000);
}

TEST_F(SafetyZones, ThePlannerRefusesAWaypointOrALegThatCrossesAZoneNamingIt) {
  const arm::RobotConfig robot = zoned_robot();
  control::LockstepSystem system(robot, options_, arm::Kinematics(robot).inverse_or_throw(kA, "a"));
  system.step();
  const Vec3 c{0.28, 0.0, 0.30};  // inside the fixture
  EXPECT_NE(refusal(system, high({kA, c}))
                .find("waypoint 2 (0.280, 0.000, 0.300) is inside keep-out zone 'fixture'"),
            std::string::npos);
  EXPECT_NE(refusal(system, high({kA, {0.22, 0.1, 0.15}})).find("waypoint 2"), std::string::npos);
  EXPECT_NE(refusal(system, high({kA, {0.22, 0.1, 0.15}})).find("outside the workspace (z below 0.200 m)"),
            std::string::npos);
  // Both ends allowed, the straight leg between them through the fixture.
  const std::string leg = refusal(system, high({{0.22, 0.08, 0.30}, kA, kB}));
  EXPECT_NE(leg.find("leg 2 (waypoint 2 to 3) passes"), std::string::npos) << leg;
  EXPECT_NE(leg.find("keep-out zone 'fixture'"), std::string::npos) << leg;
  // Around it: planned.
  EXPECT_NO_THROW(system.engine().plan(high({kA, {0.28, 0.08, 0.30}, kB}), system.engine().hold_position()));
  // Low level too.
  planner::MotionRequest low = high({kA, kB});
  low.mode = planner::Mode::low;
  EXPECT_NE(refusal(system, low).find("keep-out zone 'fixture'"), std::string::npos);
}

TEST_F(SafetyZones, ALiveIncrementThatWouldCrossIsRefusedAndNothingMoves) {
  const arm::RobotConfig robot = zoned_robot();
  arm::Kinematics k(robot);
  control::LockstepSystem system(robot, options_, k.inverse_or_throw(kA, "a"));
  for (int i = 0; i < 5; ++i) system.step();
  control::Increment inc;
  inc.seq = 1;
  inc.position = kB;  // 12 cm: more than one increment may move, so cut it in two
  inc.position = Vec3(0.30, 0.0, 0.30);
  inc.velocity_m_s = 0.05;
  try {
    system.engine().submit_increment(inc);
    FAIL() << "accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), "safety_zone");
    EXPECT_NE(std::string(e.what()).find("increment 1: the move to it passes"), std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(system.engine().busy()) << "nothing opened";
  inc.position = Vec3(0.28, 0.0, 0.30);
  EXPECT_THROW(system.engine().submit_increment(inc), Error);
  inc.position = Vec3(0.24, 0.02, 0.30);
  EXPECT_NO_THROW(system.engine().submit_increment(inc));
}

TEST_F(SafetyZones, TheLoopStopsAndFaultsWhenTheMeasuredPointLeavesTheZones) {
  // The planner would refuse the path, so the zones change under a running motion: a fixture
  // appears on the path after planning (as a person stepping in would be configured).
  arm::RobotConfig planned = zoned_robot();
  planned.safety.keep_out.clear();
  const arm::RobotConfig robot = zoned_robot();
  arm::Kinematics k(robot);
  control::LockstepSystem plan_only(planned, options_, k.inverse_or_throw(kA, "a"));
  plan_only.step();
  control::PlanResult plan = plan_only.engine().plan(high({kA, kB}), plan_only.engine().hold_position());

  control::LockstepSystem system(robot, options_, k.inverse_or_throw(kA, "a"));
  system.step();
  system.engine().start_motion(high({kA, kB}), std::move(plan));
  std::vector<std::string> events;
  for (int c = 0; c < 10000 && system.engine().busy(); ++c) {
    control::PumpOutput out;
    system.step(&out);
    for (const auto& e : out.events) events.push_back(e.event + ": " + e.message);
  }
  const auto info = system.engine().motions().back();
  EXPECT_EQ(info.status, control::MotionStatus::failed);
  EXPECT_NE(info.message.find("left the safety zones"), std::string::npos) << info.message;
  EXPECT_EQ(system.loop().mode(), rt::LoopMode::fault);
  EXPECT_EQ(system.loop().zone_stops(), 1u);
  // A controlled stop: it came to rest a little inside the box, well short of its far side.
  const Vec3 rest = k.forward(system.arm().true_position());
  EXPECT_GT(rest[0], 0.27 + 0.005);
  EXPECT_LT(rest[0], 0.29);
  bool fault_event = false;
  for (const auto& e : events)
    fault_event = fault_event || e.rfind("fault: fault: the end effector left", 0) == 0;
  EXPECT_TRUE(fault_event);
  // Reset, then a move back out of the box is taken; the loop does not trip again on the way.
  system.engine().reset();
  for (int c = 0; c < 20; ++c) system.step();
  EXPECT_EQ(system.loop().mode(), rt::LoopMode::hold);
  // From the rest point as an operator would type it off the display, to a tenth of a
  // millimetre: a short approach to it, inside the box too, then the way out.
  const Vec3 typed = (rest * 1e4).array().round() / 1e4;
  const auto back = system.engine().plan(high({typed, kA}), system.engine().hold_position());
  EXPECT_GT(back.approach.size(), 0u);
  system.engine().start_motion(high({typed, kA}), back);
  for (int c = 0; c < 10000 && system.engine().busy(); ++c) system.step();
  EXPECT_EQ(system.engine().motions().back().status, control::MotionStatus::done)
      << system.engine().motions().back().message;
  EXPECT_EQ(system.loop().zone_stops(), 1u);
}
