// After start, the control loop allocates nothing: every malloc family call and every
// operator new made on the loop's thread is counted, in lockstep and on the real periodic
// thread while a motion runs and telemetry flows.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <new>
#include <thread>

#include "telerobot/control/controller.hpp"
#include "telerobot/control/lockstep.hpp"
#include "telerobot/rt/rt_thread.hpp"
#include "telerobot/wire/json_io.hpp"

namespace {
std::atomic<uint64_t> g_loop_allocations{0};
void note() noexcept {
  if (telerobot::rt::in_loop_thread()) g_loop_allocations.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace

// glibc's own entry points, so that every allocation, C or C++, MuJoCo's included, passes here.
extern "C" {
void* __libc_malloc(size_t);
void* __libc_calloc(size_t, size_t);
void* __libc_realloc(void*, size_t);
void* __libc_memalign(size_t, size_t);
void __libc_free(void*);
void* malloc(size_t n) {
  note();
  return __libc_malloc(n);
}
void* calloc(size_t n, size_t m) {
  note();
  return __libc_calloc(n, m);
}
void* realloc(void* p, size_t n) {
  note();
  return __libc_realloc(p, n);
}
void* aligned_alloc(size_t a, size_t n) {
  note();
  return __libc_memalign(a, n);
}
int posix_memalign(void** p, size_t a, size_t n) {
  note();
  *p = __libc_memalign(a, n);
  return *p ? 0 : ENOMEM;
}
void free(void* p) {
  __libc_free(p);
}
}

using namespace telerobot;

namespace {
const char* kPaperHigh = R"({"mode":"high","velocity":0.05,"allowance":0.002,
  "waypoints":[[0.227,0.034,0.360],[0.318,0.067,0.255],[0.280,-0.100,0.300],[0.227,0.034,0.360]]})";
}

TEST(LoopNoAllocation, LockstepCyclesAllocateNothingDuringAMotion) {
  const auto robot = arm::RobotConfig::load(TELEROBOT_SOURCE_DIR "/config/robot.json");
  control::EngineOptions options;
  options.records_dir = std::filesystem::temp_directory_path() / "telerobot-noalloc-lockstep";
  options.motion_info_codec = wire::motion_info_codec();
  control::LockstepSystem system(robot, options, robot.home);
  const auto request = wire::motion_request_from_json(wire::json::parse(kPaperHigh), robot);
  system.step();
  system.engine().start_motion(request, system.engine().plan(request, system.engine().hold_position()));
  // Confirm the counter works before trusting a zero.
  rt::mark_loop_thread(true);
  void* probe = std::malloc(16);
  rt::mark_loop_thread(false);
  std::free(probe);
  ASSERT_EQ(g_loop_allocations.load(), 1u);
  g_loop_allocations = 0;
  control::PumpOutput out;
  for (int k = 0; k < 20000 && system.engine().busy(); ++k) {
    out.telemetry.clear();
    out.events.clear();
    system.engine().pump(out);
    rt::mark_loop_thread(true);
    system.loop().cycle(rt::CycleTiming{});
    rt::mark_loop_thread(false);
  }
  EXPECT_FALSE(system.engine().busy());
  EXPECT_EQ(g_loop_allocations.load(), 0u);
  system.engine().settle_history(std::chrono::seconds(10));  // its summary written, by its thread
  std::filesystem::remove_all(options.records_dir);
}

TEST(LoopNoAllocation, PeriodicThreadAllocatesNothingWhileAMotionRuns) {
  control::ControllerOptions options;
  options.robot = arm::RobotConfig::load(TELEROBOT_SOURCE_DIR "/config/robot.json");
  options.data_dir = std::filesystem::temp_directory_path() / "telerobot-noalloc-wall";
  options.motion_info_codec = wire::motion_info_codec();
  control::Controller controller(options);
  std::atomic<uint64_t> samples{0};
  controller.set_telemetry_sink(
      [&](std::span<const control::TelemetrySample> batch) { samples += batch.size(); });
  g_loop_allocations = 0;
  controller.start();
  controller.start_motion(wire::motion_request_from_json(wire::json::parse(kPaperHigh), options.robot));
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  controller.estop();
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const uint64_t allocations = g_loop_allocations.load();
  controller.shutdown();
  EXPECT_GT(samples.load(), 1000u);  // the loop really ran
  EXPECT_EQ(allocations, 0u);
  std::filesystem::remove_all(options.data_dir);
}
